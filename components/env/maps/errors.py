"""Errors raised for unreadable or invalid maps."""

from __future__ import annotations


class MapError(ValueError):
    """A map that cannot be used (bad contents, bad start, no free tile, unknown name)."""


class StartError(MapError):
    """A start that cannot be used on its map: not two integers, outside the map, or on an obstacle.

    Its own class, so a caller that set the start (``env.start``) can name its own setting.
    """


class MapFormatError(MapError):
    """A map file that does not parse; names the file, line and column (1-based).

    Args:
        message: What was wrong and what was expected.
        source: File path or a description such as ``"<string>"``.
        line: 1-based line number, or ``None`` when the error is not tied to a line.
        column: 1-based column number, or ``None``.
    """

    def __init__(self, message: str, source: str = "<string>", line: int | None = None,
                 column: int | None = None) -> None:
        self.source = source
        self.line = line
        self.column = column
        self.reason = message
        where = source
        if line is not None:
            where += f":{line}"
            if column is not None:
                where += f":{column}"
        super().__init__(f"{where}: {message}")
