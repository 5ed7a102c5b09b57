"""Matplotlib figures of the field-validation tools, written atomically."""

from __future__ import annotations

from pathlib import Path


def pyplot():
    """matplotlib's pyplot on the file-only Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_png(fig, path: Path, dpi: int = 110) -> Path:
    """Lay out ``fig``, write it to ``path`` in one commit, and close it."""
    from slsim.products.atomic import committed_files

    fig.tight_layout()
    with committed_files(Path(path)) as (tmp,):
        fig.savefig(tmp, format="png", dpi=dpi)
    pyplot().close(fig)
    return Path(path)
