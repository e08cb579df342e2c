"""The results folder and its files: layout, plan and atomic writes (`folder`),
run files (`runfile`, HDF5) and the summary table (`summary`)."""
