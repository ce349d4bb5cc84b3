"""Studies with people: a config, a blind and counterbalanced allocation
from a secret seed, the study folder, and the analysis across participants."""


class StudyError(ValueError):
    """A study folder that cannot be used as asked, or a bad request of it:
    one line, for the command line."""
