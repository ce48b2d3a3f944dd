"""What every experiment script shares: the repository's root, the shared data folder, and the writer
of the CSV tables beside the markdown ones.

Scripts import it with ``sys.path.insert(0, <experiments/>)``; it holds no experiment of its own.
"""

from __future__ import annotations

import csv
import json
import os
import re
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


#: The pages whose generated sections the benchmarks rewrite: the README's headline table, the
#: speed page's accuracy and ceiling tables.
GENERATED_PAGES = (ROOT / "README.md", ROOT / "docs" / "SPEED.md")


def update_readme_section(marker: str, md: str) -> None:
    """Replace the text between ``<!-- {marker}:start -->`` and ``<!-- {marker}:end -->`` with ``md``
    (the benchmarks' generated tables), in whichever of :data:`GENERATED_PAGES` holds the markers."""
    start, end = f"<!-- {marker}:start -->", f"<!-- {marker}:end -->"
    for page in GENERATED_PAGES:
        text = page.read_text()
        if start in text and end in text:
            page.write_text(re.sub(f"({re.escape(start)}\n).*?({re.escape(end)})", lambda mt: mt.group(1) + md + mt.group(2), text, flags=re.S))
            return
    raise SystemExit(f"no page holds the {start} / {end} markers ({', '.join(str(p.relative_to(ROOT)) for p in GENERATED_PAGES)})")


def write_benchmark(out: str | os.PathLike[str], stem: str, title: str, res: Mapping[str, Any], md: str, readme_marker: str | None = None) -> None:
    """A benchmark's results: ``<stem>.json`` and ``<stem>.md`` (headed ``# title``) in ``out``, the
    generated section ``readme_marker`` (README or docs/SPEED.md) rewritten when given, and the JSON on standard output."""
    path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    (path / f"{stem}.json").write_text(json.dumps(res, indent=2) + "\n")
    (path / f"{stem}.md").write_text(f"# {title}\n\n" + md)
    if readme_marker:
        update_readme_section(readme_marker, md)
    print(json.dumps(res, indent=2))
