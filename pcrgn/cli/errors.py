"""The command line's failure paths: bad input ends in one line on stderr and exit code 2.

Typer's default prints a usage block and a boxed message for a bad option, and a long
traceback for errors found inside a command. Here every Typer exception (its vendored click's
usage errors included) is printed as one line, and the checks below find unwritable outputs
before any work starts.
"""

from __future__ import annotations

import errno
import sys
import tempfile
from pathlib import Path
from typing import Any

import typer
from typer._click.exceptions import NoArgsIsHelpError  # Typer vendors click; this one has no public name
from typer.core import TyperGroup


class OneLineErrors(TyperGroup):
    """The root command group: a usage error prints `Error: <message>` and nothing else."""

    def main(self, args: Any = None, prog_name: str | None = None, standalone_mode: bool = True, **extra: Any) -> Any:
        if not standalone_mode:
            return super().main(args, prog_name, standalone_mode=False, **extra)
        try:
            code = super().main(args, prog_name, standalone_mode=False, **extra)
        except NoArgsIsHelpError as error:
            error.show()  # a bare group prints its help, as before
            sys.exit(error.exit_code)
        except typer.TyperException as error:  # every usage error and bad parameter
            typer.echo(f"Error: {error.format_message()}", err=True)
            sys.exit(error.exit_code)
        except typer.Abort:
            typer.echo("Aborted.", err=True)
            sys.exit(1)
        sys.exit(code if isinstance(code, int) else 0)


def bad(option: str, message: str) -> typer.BadParameter:
    """The exception for a bad value of `option`: `Invalid value for '<option>': <message>`."""
    return typer.BadParameter(message, param_hint=f"'{option}'")


def _why_not(error: OSError, folder: Path) -> str:
    """Why nothing can be made in `folder`, in words. In a folder that exists, "No such file or
    directory" means a file system that takes no new files (a virtual one such as /proc)."""
    if error.errno == errno.ENOENT and folder.is_dir():
        return f"the file system of {folder} takes no new files: it is a virtual one, not storage"
    return error.strerror or str(error)


def _nearest_folder(path: Path) -> Path:
    """`path` or its nearest ancestor that exists."""
    return next(folder for folder in (path, *path.parents) if folder.exists())


def _probe(folder: Path, option: str) -> None:
    """Create and delete a file in `folder`: the only check that holds for every cause (read-only
    file systems, permissions, a full disk's metadata)."""
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".pcrgn-probe-"):
            pass
    except OSError as error:
        raise bad(option, f"cannot write in {folder} ({_why_not(error, folder)})") from None


def writable_folder(path: Path, option: str = "--out") -> Path:
    """`path` as a folder that exists (created if needed) and can be written; BadParameter if not."""
    if path.exists() and not path.is_dir():
        raise bad(option, f"{path} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        reason = _why_not(error, _nearest_folder(path))
        raise bad(option, f"cannot create the folder {path} ({reason})") from None
    _probe(path, option)
    return path


def writable_file(path: Path, option: str = "--out") -> Path:
    """`path` as a file that can be written (its folder created if needed); BadParameter if not."""
    if path.is_dir():
        raise bad(option, f"{path} is a folder; give a file name such as {path / 'results.json'}")
    writable_folder(path.parent, option)
    return path
