"""mkdocs-gen-files entry (mkdocs.yml, plugins: gen-files): writes the generated reference pages."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import mkdocs_gen_files

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
if str(REPO) not in sys.path:  # mavreact is imported from the checkout, installed or not
    sys.path.insert(0, str(REPO))

_spec = importlib.util.spec_from_file_location("mavreact_docs_reference", HERE / "reference.py")
reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(reference)

for page, build in reference.PAGES.items():
    with mkdocs_gen_files.open(page, "w") as out:
        out.write(build())
    mkdocs_gen_files.set_edit_path(page, "gen/reference.py")

for page, source in reference.INCLUDED.items():
    with mkdocs_gen_files.open(page, "w") as out:
        out.write((REPO / source).read_text(encoding="utf-8"))
    mkdocs_gen_files.set_edit_path(page, f"../{source}")
