"""The report's tables from summary rows alone: the group table, the
aspect-ratio correction table and the size-effect fit of one or more
summary.csv files (a study's passes run into different folders, or a study
whose run files are gone), merged by run id (a run listed twice counts once:
its done row, else its first).

    python scripts/summary_tables.py docs/results/size_effect/summary.csv \
        results/pass3/summary.csv [--aspect-ratio 2] [--merged-csv merged.csv]

`dem-size report A B ... --out DIR` makes the whole report of such sources
(the tables, the analyses, and the curves of the runs whose files are at
hand); this script prints the tables alone, and writes the merged rows as
they are stored (--merged-csv). With --aspect-ratio, the group table keeps
only that H/D.
"""

from __future__ import annotations

import argparse
import os

import numpy as np
import pandas as pd

from dem_size.report import analyses, table
from dem_size.report.table import group_summary, markdown_table, with_defaults


def raw_merged_rows(paths: list[str], text: bool = False) -> pd.DataFrame:
    """The rows of the files merged by run id as they are stored: a done row wins
    over a missing or failed one of the same run, then the first; each run where
    its first row was. With ``text``, every value as its file has it (so that a
    file written back keeps its numbers' digits and integers)."""
    frames = [pd.read_csv(p, dtype=str, keep_default_na=False) if text else
              pd.read_csv(p, dtype={"run_id": str}) for p in paths]
    rows = pd.concat(frames, ignore_index=True)
    first = rows.drop_duplicates("run_id", keep="first").index
    place = pd.Series(range(len(first)), index=rows.loc[first, "run_id"])
    order = (rows["status"] != "done").astype(int)
    rows = (rows.assign(_order=order).sort_values("_order", kind="stable")
            .drop_duplicates("run_id", keep="first").drop(columns="_order"))
    rows = rows.assign(_place=rows["run_id"].map(place)).sort_values("_place")
    return rows.drop(columns="_place").reset_index(drop=True)


def write_merged(paths: list[str], out: str) -> None:
    """The merged rows, as stored, into ``out`` (which may be one of ``paths``:
    it is replaced only once the whole file is written)."""
    tmp = f"{out}.tmp"
    raw_merged_rows(paths, text=True).to_csv(tmp, index=False)
    os.replace(tmp, out)


def merged_rows(paths: list[str]) -> pd.DataFrame:
    """The rows of the files merged as `dem-size report` merges its sources
    (`report.table.merged_rows`), for the tables."""
    rows, notes = table.merged_rows(paths)
    for line in notes:
        print(f"note: {line}")
    return with_defaults(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("summaries", nargs="+", help="summary.csv files")
    parser.add_argument("--aspect-ratio", type=float, default=None,
                        help="show only this H/D in the group table")
    parser.add_argument("--merged-csv", default=None,
                        help="also write the merged rows, as stored, to this file (the "
                             "first file's order; it may be one of the inputs)")
    args = parser.parse_args()
    if args.merged_csv:
        write_merged(args.summaries, args.merged_csv)
    rows = merged_rows(args.summaries)
    done = rows[rows["status"] == "done"]
    print(f"{len(rows)} runs from {len(args.summaries)} file(s), {len(done)} done\n")
    groups = group_summary(rows)
    groups = groups[groups["confinement_mpa"] == 0]
    shown = groups if args.aspect_ratio is None else groups[
        np.isclose(groups["aspect_ratio"], args.aspect_ratio)]
    print(markdown_table(shown.reset_index(drop=True)))
    print()
    print(analyses.correction_markdown(analyses.correction_table(groups)))
    print()
    fits, skipped = analyses.size_law_fits(done)
    if fits:
        print(analyses.size_law_table(fits).to_string(index=False))
    for line in skipped:
        print(line)


if __name__ == "__main__":
    main()
