"""Output paths of the sub-commands: missing folders are created up front, so a bad path fails before any work."""

from __future__ import annotations

from pathlib import Path


def output_dir(option: str, path: str | Path | None) -> None:
    """``path`` (``None``: not asked for) as an output folder, created now with its parents;
    ``ValueError`` naming ``option`` if it cannot be."""
    if path is None:
        return
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{option}: {str(path)!r} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:  # a file higher up, no permission, ...
        raise ValueError(f"{option}: cannot create folder {str(path)!r}: {e.strerror}") from None


def output_file(option: str, path: str | Path | None, figure: bool = False) -> None:
    """``path`` (``None``: not asked for) as an output file, its parent folders created now; with
    ``figure``, its suffix must name an image format Matplotlib writes."""
    if path is None:
        return
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{option}: {str(path)!r} is a folder, not a file")
    if figure:
        from matplotlib.backend_bases import FigureCanvasBase

        formats = sorted(FigureCanvasBase.get_supported_filetypes())
        if path.suffix[1:].lower() not in formats:
            raise ValueError(f"{option}: {str(path)!r} must end in one of {', '.join('.' + f for f in formats)}")
    output_dir(option, path.parent)
