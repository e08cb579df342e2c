"""The packing cache: a packing is made once per (D, H, grading, seed, generator
version, preparation) and reused by every run that shares them."""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
from dataclasses import asdict
from pathlib import Path

from .generate import (CAST, CORING_MARGIN, CORING_VERSION, GENERATOR_VERSION, SOLID_FRACTION,
                       PackingReport, make_packing)
from .grading import Grading
from .packing import Packing, read_packing_csv, write_packing_csv


#: the arithmetic a cached packing was made with, in its record (not its key, so
#: that run ids stay): 2 = every power, cosine and sphere mass the C library's
#: (`core.libm`, 2026-12-21). A record without it may have been made on an
#: AVX-512 machine with NumPy's CPU-dispatched power in the packing DEM's
#: masses, another packing than the code makes now on any machine: such an
#: entry is made again once (on an AVX2 machine the same packing, bit for bit).
ARITHMETIC = 2


def default_cache_dir() -> Path:
    return Path(os.environ.get("DEM_SIZE_CACHE", Path.home() / ".cache" / "dem-size")) / "packings"


def packing_key(diameter: float, height: float, grading: Grading, seed: int,
                preparation: str = CAST, generator: str = GENERATOR_VERSION) -> dict:
    """Everything a packing depends on, as the cache keys it (SI units). A cast
    packing's key has no preparation (it is the key packings always had); a
    cored one's names it, with the coring's version and margin. The generator
    is the version that makes it (`generate.GENERATORS`)."""
    coring = ({} if preparation == CAST else
              {"preparation": preparation, "coring_version": CORING_VERSION,
               "coring_margin_d_max": CORING_MARGIN})
    return {**coring, "diameter_m": round(diameter, 12), "height_m": round(height, 12),
            "grading": {k: (list(v) if isinstance(v, tuple) else v)
                        for k, v in asdict(grading).items()},
            "seed": int(seed), "solid_fraction": SOLID_FRACTION,
            "generator_version": generator}


def cache_paths(key: dict, cache_dir: Path | None = None) -> tuple[Path, Path]:
    """The packing CSV and its JSON record in the cache, for a `packing_key`."""
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:20]
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    return folder / f"{digest}.csv", folder / f"{digest}.json"


def usable_record(key: dict, cache_dir: Path | None = None) -> dict | None:
    """The cache's record of the packing of ``key`` where a run would use the
    entry as it is (its file, its key and the arithmetic of today's code), else
    None: the entry is missing or is made again by the next run."""
    csv, meta = cache_paths(key, cache_dir)
    if not (csv.exists() and meta.exists()):
        return None
    record = json.loads(meta.read_text())
    return record if record.get("key") == key and record.get("arithmetic") == ARITHMETIC else None


def cached_packing(diameter: float, height: float, grading: Grading, seed: int,
                   cache_dir: Path | None = None, threads: int | None = None,
                   preparation: str = CAST, generator: str = GENERATOR_VERSION
                   ) -> tuple[Packing, dict]:
    """The packing for these inputs, from the cache or made (and stored) now.
    Returns it with its record: the key, the report, and the file it is in."""
    key = packing_key(diameter, height, grading, seed, preparation, generator)
    csv, meta = cache_paths(key, cache_dir)
    folder = csv.parent
    folder.mkdir(parents=True, exist_ok=True)
    # runs of a study that share a packing (they differ only in their loading) run
    # at the same time: the first makes it while the others wait on its lock
    with open(csv.with_suffix(".lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        record = usable_record(key, cache_dir)
        if record is not None:
            return read_packing_csv(csv), record
        packing, report = make_packing(diameter, height, grading, seed, preparation,
                                       threads=threads, generator=generator)
        tmp = csv.with_name(f".{csv.name}.tmp-{os.getpid()}")
        write_packing_csv(packing, tmp)
        tmp.replace(csv)
        record = {"key": key, "report": asdict(report), "file": str(csv),
                  "arithmetic": ARITHMETIC}
        tmp = meta.with_name(f".{meta.name}.tmp-{os.getpid()}")
        tmp.write_text(json.dumps(record, indent=1))
        tmp.replace(meta)  # the record appears last: a half-made entry is never used
        # the file as stored (9 significant figures), not the packing in memory:
        # the run that made the packing and every later run get the same numbers
        return read_packing_csv(csv), record


def describe(report: PackingReport | dict) -> str:
    r = report if isinstance(report, dict) else asdict(report)
    return (f"{r['n_particles']} particles, solid fraction {r['solid_fraction']:.3f}, "
            f"aggregate share {r['aggregate_volume_fraction']:.3f}, mean overlap "
            f"{100 * r['mean_overlap_ratio']:.3f} % of the radius "
            f"(largest {100 * r['max_overlap_ratio']:.2f} %)")
