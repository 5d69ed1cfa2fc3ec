"""Base exception of the skill library; each module defines precise subclasses."""


class SkillsError(Exception):
    """Base class of every error raised by :mod:`skills`."""


class FileFormatError(SkillsError, ValueError):
    """A data file that is corrupt, of another kind, or of an unsupported version.

    The message names the file, the field and the expected value.
    """
