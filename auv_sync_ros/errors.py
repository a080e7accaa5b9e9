"""Typed exceptions of auv_sync_ros.

Every error that bad input can cause derives from :class:`AuvSyncError`; the CLI and the nodes
turn it into one line on stderr and exit code 2 (:data:`EXIT_USAGE`), never a traceback.
"""

from __future__ import annotations

EXIT_USAGE = 2
"""Exit code for bad input: configuration, parameters, files or command-line arguments."""


class AuvSyncError(Exception):
    """Base class of every error auv_sync_ros raises on purpose."""


class ConfigError(AuvSyncError, ValueError):
    """A configuration value violates its constraint.

    Parameters
    ----------
    key : str
        Dotted path of the offending key, e.g. ``osm_adp.rho_inf``.
    constraint : str
        What the value must satisfy, e.g. ``must be < osm_adp.rho0 (3.0)``.
    """

    def __init__(self, key: str, constraint: str) -> None:
        self.key = key
        self.constraint = constraint
        super().__init__(f"{key}: {constraint}" if key else constraint)


class ParameterError(ConfigError):
    """A ROS parameter is out of its declared range or has the wrong type (same form as ConfigError)."""


class ModelError(AuvSyncError, ValueError):
    """A state or input cannot be used by the model (non-finite, or |theta| too close to 90 deg)."""


class UnsupportedError(AuvSyncError):
    """An engine does not support a feature the scenario uses (the message names the feature and what to use).

    Parameters
    ----------
    feature : str
        The scenario key of the feature, e.g. ``navigation.mode``.
    message : str
    """

    def __init__(self, feature: str, message: str) -> None:
        self.feature = feature
        super().__init__(message)


class BagError(AuvSyncError):
    """A path is not a readable rosbag2 bag, or a bag lacks what the analysis needs."""


class GraphError(AuvSyncError):
    """The ROS graph could not be started or a node died; the message names the node."""
