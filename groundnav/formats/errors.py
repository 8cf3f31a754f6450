"""The one error every file reader raises: what was wrong and where."""

from __future__ import annotations


class FileFormatError(ValueError):
    """A file that cannot be read, located by line number or JSON path.

    Attributes:
        source: The file name (or "<text>" for a string).
        reason: What is wrong, in plain words.
        line: 1-based line number, for text formats.
        json_path: Location such as "mission.items[3].params[6]", for JSON formats.
    """

    def __init__(
        self,
        source: str,
        reason: str,
        line: int | None = None,
        json_path: str | None = None,
    ) -> None:
        self.source = source
        self.reason = reason
        self.line = line
        self.json_path = json_path
        if line is not None:
            where = f"{source}:{line}"
        elif json_path is not None:
            where = f"{source}: {json_path}"
        else:
            where = source
        super().__init__(f"{where}: {reason}")


def read_error_text(path: object, exc: Exception) -> str:
    """One line for a file that could not be read, naming the file once.

    A `FileFormatError` already starts with the file and the line; an `OSError` says
    only what the system said ("No such file or directory"), so the path goes first.
    """
    if isinstance(exc, FileFormatError):
        return str(exc)
    if isinstance(exc, OSError):
        return f"cannot open {path}: {exc.strerror or exc}"
    return f"{path}: {exc}"
