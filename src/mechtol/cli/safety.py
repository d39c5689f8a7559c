"""Safe edges of the study commands: names printed literally, files read and written with care.

Names come from user files (study names, joint names, patterns, units) and are printed in four
languages: Rich console markup, HTML, Markdown and matplotlib's mathtext (TeX).  Each has an
escape function here, so that ``[/]``, ``<script>``, ``|`` or ``$\\alpha$`` print as written.
Input files are read as UTF-8 with a size cap and a one-line error, and noted as inputs; output
paths are checked before anything is computed (:mod:`mechtol._files`: never an input, a link, a
FIFO, or a file mechtol did not write), and a report never overwrites a folder mechtol did not
write.
"""

from __future__ import annotations

import html
import os
import re
from pathlib import Path

from .._files import check_target
from ..errors import InputError

__all__ = [
    "REPORT_MARK",
    "check_output_file",
    "check_report_dir",
    "escape_html",
    "escape_markdown",
    "escape_rich",
    "escape_tex",
]

REPORT_MARK = ".mechtol-report"  # written into every report folder: mechtol may overwrite it


def escape_rich(text: object) -> str:
    """``text`` for Rich markup: every ``[`` is escaped, so nothing is read as a style tag.

    >>> escape_rich("[/] and [blink red]zz")
    '\\\\[/] and \\\\[blink red]zz'
    """
    return re.sub(r"(\\*)\[", r"\1\1\\[", str(text))


def escape_html(text: object) -> str:
    """``text`` for HTML (``<``, ``>``, ``&`` and both quotes)."""
    return html.escape(str(text), quote=True)


def escape_markdown(text: object) -> str:
    """``text`` for Markdown, as literal characters: punctuation that Markdown (or the HTML
    it may carry) reads is backslash-escaped, ``<`` and ``&`` as entities, newlines as spaces.

    >>> escape_markdown("<script>|a_1")
    '&lt;script&gt;\\\\|a\\\\_1'
    """
    s = " ".join(str(text).splitlines())
    s = s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return re.sub(r"([\\`*_{}\[\]()#+!|~$])", r"\\\1", s)


def escape_tex(text: object) -> str:
    """``text`` for a matplotlib label: ``$`` (mathtext) and ``\\`` printed literally.

    >>> escape_tex("$\\\\alpha$ 10%")
    '\\\\$\\\\\\\\alpha\\\\$ 10%'
    """
    return str(text).replace("\\", "\\\\").replace("$", r"\$")


def _writable_folder(folder: Path, option: str) -> None:
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{option} {folder}: the folder is not writable")


def check_output_file(
    path: Path, option: str, suffixes: tuple[str, ...], *, force: bool = False,
    inputs: tuple[Path | None, ...] = (),
) -> None:  # fmt: skip
    """Refuse an output file before anything is computed: an unknown format, or what
    :func:`mechtol._files.check_target` refuses (an input, a link, a FIFO or device, a file
    mechtol did not write unless ``force``, a missing or read-only folder)."""
    if str(path) == "":
        raise InputError(f"{option} needs a file name")
    if path.suffix.lower() not in suffixes and not path.is_dir():
        raise InputError(f"{option} {path}: unknown format {path.suffix or '(none)'!r}; use "
                         f"{', '.join(suffixes)}")  # fmt: skip
    check_target(path, option, force=force, inputs=inputs)


def check_report_dir(path: Path, *, force: bool = False, option: str = "--report") -> None:
    """Refuse a report folder that is empty text, a file, a link, not writable, or not empty
    and not written by mechtol (``force`` allows the last)."""
    if str(path) == "":
        raise InputError(f"{option} needs a folder name")
    if path.is_symlink():
        raise InputError(f"{option} {path}: is a symbolic link; mechtol does not follow it")
    if path.exists() and not path.is_dir():
        raise InputError(f"{option} {path}: exists and is not a folder")
    if path.is_dir():
        try:
            entries = list(path.iterdir())
        except OSError as exc:
            raise InputError(f"{option} {path}: cannot list the folder ({exc.strerror})") from None
        if entries and not (path / REPORT_MARK).is_file() and not force:
            raise InputError(f"{option} {path}: the folder is not empty and holds no mechtol "
                             "report; choose another folder or add --force")  # fmt: skip
        _writable_folder(path, option)
        return
    parent = path.parent if str(path.parent) else Path(".")
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(f"{option} {path}: {parent} is not a folder")
    _writable_folder(parent, option)
