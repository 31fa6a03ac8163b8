"""Files: the formation file format and the one atomic writer every output goes through.

:mod:`closeranks.io.atomic` writes bytes, text, JSON, NumPy archives and anything a
library writes to a path (figures, animations) atomically; :mod:`closeranks.io.fileformat`
turns ``closeranks.formation/1`` documents into plain arrays (with the checks of ids and
links of :mod:`closeranks.io.checks`), :mod:`closeranks.io.reading` reads them from a file
and :mod:`closeranks.io.writer` writes them (none knows anything of
:class:`~closeranks.Formation`).
"""

from .atomic import open_atomic, replacing, write_bytes, write_json, write_npz, write_text
from .fileformat import FORMAT, ParsedFormation, parse
from .reading import read
from .writer import write_document

__all__ = [
    "FORMAT",
    "ParsedFormation",
    "open_atomic",
    "parse",
    "read",
    "replacing",
    "write_bytes",
    "write_document",
    "write_json",
    "write_npz",
    "write_text",
]
