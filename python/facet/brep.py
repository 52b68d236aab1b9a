"""B-Rep files: facet.brep.load(path), save(brep, path), validate(brep), from_json(text)."""
import os
from typing import List, Union

from . import _facet

PathLike = Union[str, "os.PathLike[str]"]


def load(path: PathLike) -> "_facet.BRep":
    """Reads a B-Rep file (brep::load; built and validated). Raises facet.Error naming the file."""
    return _facet._brep_load(path)


def save(brep: "_facet.BRep", path: PathLike) -> None:
    """Writes a B-Rep file (brep::save)."""
    _facet._brep_save(brep, path)


def validate(brep: "_facet.BRep") -> List[str]:
    """The validity check's violations, one line each; empty when the B-Rep is valid."""
    return _facet._brep_validate(brep)


def from_json(text: str) -> "_facet.BRep":
    """A B-Rep from its file's JSON document (brep::fromJson)."""
    return _facet._brep_from_json(text)
