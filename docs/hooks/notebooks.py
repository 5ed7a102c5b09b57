"""mkdocs hook: the notebook pages show the notebooks executed.

mkdocs-jupyter (``execute: true``, ``allow_errors: false`` in mkdocs.yml)
runs each notebook in the folder it reads it from, but the notebooks run
from the repository root: they read ``scenes/`` and write ``out/``. So
this hook gives mkdocs-jupyter copies in a fresh scratch folder laid out
as tests/test_notebooks.py lays one out (``scenes/`` linked, ``out/``
written there, nothing kept from an earlier build), and sets the
notebooks' small-size switch, ``SLSIM_NOTEBOOK_SMALL=1``, unless it is
already set. A cell that raises fails the build.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from mkdocs.plugins import event_priority
from mkdocs.structure.files import File

#: Where the pages are read from instead of docs/, under the repository
#: root (``/build/`` is ignored by git): ``notebooks/`` in it holds the
#: copies and is the folder they run in.
SCRATCH = Path("build", "docs")


@event_priority(50)  # before mkdocs-jupyter takes the notebooks over
def on_files(files, config):
    root = Path(config.config_file_path).resolve().parent
    scratch = root / SCRATCH
    if scratch.exists():
        shutil.rmtree(scratch)
    run_dir = scratch / "notebooks"
    run_dir.mkdir(parents=True)
    (run_dir / "scenes").symlink_to(root / "scenes", target_is_directory=True)
    os.environ.setdefault("SLSIM_NOTEBOOK_SMALL", "1")  # the kernels inherit it
    for page in [f for f in files if Path(f.src_uri).parent == Path("notebooks") and f.src_uri.endswith(".ipynb")]:
        shutil.copyfile(page.abs_src_path, scratch / page.src_uri)
        files.remove(page)
        files.append(File(page.src_uri, src_dir=str(scratch), dest_dir=config.site_dir,
                          use_directory_urls=config.use_directory_urls))
    return files
