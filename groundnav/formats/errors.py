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
