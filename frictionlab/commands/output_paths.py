"""Check the CLI's output paths before any work is done.

One rule for every command: an output (file or folder) may be new, but the folder it goes into
must already exist. Nothing creates missing parent folders silently, and a bad path fails in
a fraction of a second with the option's name instead of after a run or a 15 s design.
"""

from __future__ import annotations

from pathlib import Path


def check_output_file(path: Path | str, option: str) -> Path:
    """Return ``path`` if a file can be written there, else raise ``ValueError``.

    Parameters
    ----------
    path : Path or str
        The output file the user named.
    option : str
        The option it came from (``"--save"``), named in the message.

    Raises
    ------
    ValueError
        If ``path`` is an existing directory, or its parent folder does not exist or is not a
        folder.

    Examples
    --------
    >>> check_output_file("/nonexistent/dir/x.npz", "--save")
    Traceback (most recent call last):
    ...
    ValueError: --save: expected a file in an existing folder; got '/nonexistent/dir/x.npz' (folder '/nonexistent/dir' does not exist)
    """
    out = Path(path)
    if out.is_dir():
        raise ValueError(f"{option}: expected a file path; got {str(out)!r}, which is a folder")
    _check_parent(out, option, "a file")
    return out


def check_output_folder(path: Path | str, option: str) -> Path:
    """Return ``path`` if it is a folder or can be made one in an existing folder.

    Raises
    ------
    ValueError
        If ``path`` exists and is not a folder, or its parent folder does not exist.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{option}: expected a folder; got {str(out)!r}, which is a file")
    if not out.exists():
        _check_parent(out, option, "a folder")
    return out


def _check_parent(out: Path, option: str, what: str) -> None:
    parent = out.parent
    if not parent.is_dir():
        why = "is not a folder" if parent.exists() else "does not exist"
        raise ValueError(
            f"{option}: expected {what} in an existing folder; got {str(out)!r} "
            f"(folder {str(parent)!r} {why})"
        )
