"""Reports of a study's results: the summary table per group, the figures,
report.md, and the VTK export of a run (see `page`, `figures`, `vtk`)."""

from .page import Report, build_report
from .vtk import ExportError, export_vtk

__all__ = ["Report", "build_report", "ExportError", "export_vtk"]
