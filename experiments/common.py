"""What every experiment script shares: the repository's root, the shared data folder, and the writer
of the CSV tables beside the markdown ones.

Scripts import it with ``sys.path.insert(0, <experiments/>)``; it holds no experiment of its own.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

#: The repository's root (the folder holding ``experiments/``).
ROOT = Path(__file__).resolve().parents[1]
#: The shared data folder: ``$ISOBRIDGE_SHARED``, else ``../shared`` beside the repository.
SHARED = Path(os.environ.get("ISOBRIDGE_SHARED", ROOT.parent / "shared"))
#: The shared real records (PEER AT2); never copied into the repository.
GM = SHARED / "ground_motions"


def write_csv(path: str | os.PathLike[str], rows: Sequence[Mapping[str, Any]]) -> None:
    """``rows`` (dicts with the same keys, in order) as a CSV table with a header."""
    if not rows:
        raise ValueError(f"{path}: no rows to write")
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


__all__ = ["GM", "ROOT", "SHARED", "write_csv"]
