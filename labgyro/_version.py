"""The installed version of the ``labgyro`` distribution, shared by its four import packages."""

from importlib import metadata

DISTRIBUTION = "labgyro"


def package_version() -> str:
    """Version of the installed ``labgyro`` distribution, or ``0+unknown`` when run uninstalled."""
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        return "0+unknown"
