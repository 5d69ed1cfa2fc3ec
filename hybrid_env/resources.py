"""Where the package's data files are: the robot models and the ``configs/`` tree.

Everything a run reads besides code is found here, and only here: the MJCF models
(:func:`asset_path`, ``hybrid_env/assets/``) and the ``configs/`` tree (:func:`config_path`:
option libraries, named configurations, demonstrations, DMPs, behaviour trees, training,
optimisation and RL Zoo configs, committed policies and their sidecars). Both are located in
one way, through :func:`importlib.resources.files` of this package, so a source checkout, an
editable install and an installed wheel resolve the same names to the same files.

Why ``configs/`` stays at the top of the repository, with ``hybrid_env/configs`` a symbolic link
to it (``../configs``), instead of moving into the package: the README's commands, the
experiment configs (``dmp: configs/dmps/iiwa14/grasp.npz``), the tests and the results files
name ``configs/...`` relative to the repository root, and so do the files other work adds
(``configs/rl_zoo/``); all of them keep working unchanged. Through the link the package sees
that same tree as ``hybrid_env/configs``, and building a wheel copies the linked files into it
as package data (``[tool.setuptools.package-data]`` in ``pyproject.toml``: every file of
``configs/``). A setuptools ``package-dir`` mapping without the link would ship the files but
leave a source checkout without ``hybrid_env/configs``, so the code would need a second way to
find them there (and an editable install would resolve to the checkout it was installed from,
not to the one being run).

Paths are returned resolved (absolute, the link followed): in a checkout they read
``<repository>/configs/...``, in an installed wheel ``<site-packages>/hybrid_env/configs/...``.
Defaults for writing (a new demonstration, a stored configuration) are paths here as well; the
commands that write them run from a checkout.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from hybrid_env.errors import HybridEnvError

ASSETS = "assets"
"""The folder of the MJCF models inside the package."""
CONFIGS = "configs"
"""The folder (a link to the repository's ``configs/`` in a checkout) of the data files."""


class PackageDataError(HybridEnvError, OSError):
    """The package is imported from somewhere its data files cannot be read as files (a zip)."""


def package_dir() -> Path:
    """The folder of the installed :mod:`hybrid_env` package, resolved.

    Raises:
        PackageDataError: the package is not imported from a folder (e.g. from a zip archive).
    """
    root = resources.files("hybrid_env")
    if not isinstance(root, Path):
        raise PackageDataError(
            f"hybrid_env is imported from {root!r}, not from a folder; install it with pip "
            f"(the wheel unpacks into site-packages) to use its data files"
        )
    return root.resolve()


def config_path(*parts: str) -> Path:
    """A file or folder of the ``configs/`` tree, e.g. ``config_path("options", "iiwa14.yaml")``.

    Args:
        parts: path components below ``configs/``; none gives the folder itself.

    Returns:
        The absolute path; it need not exist (a default output, for instance).
    """
    return (package_dir() / CONFIGS).resolve().joinpath(*parts)


def asset_path(*parts: str) -> Path:
    """A file or folder of the package's MJCF models, e.g. ``asset_path("iiwa14.xml")``.

    Args:
        parts: path components below ``hybrid_env/assets/``; none gives the folder itself.

    Returns:
        The absolute path; it need not exist.
    """
    return package_dir().joinpath(ASSETS, *parts)
