"""Exception hierarchy: every error walktune raises on purpose derives from WalktuneError."""


class WalktuneError(Exception):
    """Root of walktune's own errors; the CLI turns these into one line and exit code 2."""


class InvalidGainsError(WalktuneError, ValueError):
    """A gain vector or gains file breaks a rule (length, NaN, bounds, unknown name)."""


class RobotModelError(WalktuneError, ValueError):
    """A robot profile or a robot model file cannot be used."""


class TrajectoryError(WalktuneError, ValueError):
    """A trajectory specification is not feasible for the planner."""


class ConfigurationError(WalktuneError, ValueError):
    """A setting (duration, budget, algorithm, ...) is out of its valid range."""


class StudyError(WalktuneError, RuntimeError):
    """A study file is missing, unreadable or inconsistent with the requested settings."""
