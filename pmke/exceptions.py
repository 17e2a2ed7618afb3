"""Named errors of pmke.

Every error a user can cause (a bad file, a bad config, an unknown robot) is a
:class:`PmkeError`; the command line prints its message as one line on stderr
and exits with status 2. Numerical trouble during planning is *not* an error:
it is reported in the result.
"""


class PmkeError(Exception):
    """Base class of the errors a user can cause; the message names the culprit.

    Messages are folded onto one line, since they often quote a parser's text.
    """

    def __init__(self, message: str = "") -> None:
        super().__init__(" ".join(str(message).split()))


def expect_path(where: str, value, error: type[PmkeError]):  # noqa: ANN001, ANN201
    """``value`` if it is a path (str or os.PathLike), else ``error`` naming ``where``: the API's border."""
    import os

    if isinstance(value, (str, os.PathLike)):
        return value
    raise error(f"{where}: expected a path (str or pathlib.Path), got {type(value).__name__}")


def expect_name(where: str, value, error: type[PmkeError]) -> str:  # noqa: ANN001
    """``value`` if it is a str, else ``error`` naming ``where``: the API's border for names."""
    if isinstance(value, str):
        return value
    raise error(f"{where}: expected a name (a str), got {type(value).__name__} {value!r}"[:200])


def did_you_mean(word: str, choices) -> str:
    """`` (did you mean 'x'?)`` for the nearest of ``choices``, or an empty string."""
    import difflib

    near = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.5)
    return f" (did you mean '{near[0]}'?)" if near else ""


class ConfigError(PmkeError):
    """A YAML run configuration is missing, malformed or invalid."""


class RobotError(PmkeError):
    """A robot cannot be loaded: bad URDF, unknown name, missing frame."""


class PathError(PmkeError):
    """A path specification is invalid (zero length, NaN, wrong dimension)."""


class ResultError(PmkeError):
    """A result folder is missing or incomplete."""


class SettingsError(PmkeError):
    """A planner setting has an impossible value; ``field`` names the setting.

    Raised by the typed planner settings, which know nothing of config files: the
    config layer adds where in the file the setting was written.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field, self.reason = field, " ".join(str(message).split())
        super().__init__(f"{field}: {self.reason}")


class PlannerError(PmkeError):
    """A planner cannot run on this robot and task (for instance: no redundancy to optimise)."""


class SweepError(PmkeError):
    """A sweep file is malformed, or a sweep's table cannot be written."""
