"""Where the package's files are: the Hydra configs, and the checkout's published results.

In a checkout (an editable install, the tests) the configs are the repository's ``configs/``; an
installed wheel carries the same files as the package data ``primer_il/configs/`` (see
``pyproject.toml``). Published benchmark tables go to the checkout's ``docs/results/``; an
installed package has no such folder, so publishing there needs a checkout.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
_CHECKOUT = _PACKAGE.parent


def _is_config_dir(path: Path) -> bool:
    return (path / "train.yaml").is_file() and (path / "expert").is_dir()


def config_dir() -> Path:
    """The directory of ``train.yaml`` and the config groups."""
    for candidate in (_CHECKOUT / "configs", _PACKAGE / "configs"):
        if _is_config_dir(candidate):
            return candidate
    raise FileNotFoundError(
        f"no configs found: neither {_CHECKOUT / 'configs'} (a checkout) nor {_PACKAGE / 'configs'} "
        "(an installed wheel) holds train.yaml; reinstall the package"
    )


def results_dir() -> Path | None:
    """The checkout's ``docs/results/``, or ``None`` when the package runs from an installed wheel."""
    path = _CHECKOUT / "docs" / "results"
    return path if path.is_dir() and _is_config_dir(_CHECKOUT / "configs") else None


CONFIG_DIR = str(config_dir())
