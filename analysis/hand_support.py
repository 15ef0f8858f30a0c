"""Helpers for analysis/hand.ipynb: the composed ``hand_ilc`` config, optionally reduced for a quick run."""

from __future__ import annotations

from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import DictConfig, OmegaConf

from ilcframe.config.store import conf_dir


def ilc_config(root: Path | None = None, fingers: tuple[str, ...] | None = None,
               tf: float | None = None) -> DictConfig:
    """``python -m ilcframe experiment=hand_ilc``'s config; ``fingers``/``tf`` keep some fingers / shorten the grasp.

    ``root``: a directory holding ``conf/`` (a checkout); default the installed package's configs (``conf_dir()``).
    """
    configs = Path(root) / "conf" if root is not None and (Path(root) / "conf").is_dir() else conf_dir()
    with initialize_config_dir(config_dir=str(configs), version_base="1.3"):
        cfg = compose("config", overrides=["experiment=hand_ilc"])
    raw = OmegaConf.to_container(cfg, resolve=True)
    if fingers is not None:
        raw["hand"]["fingers"] = {k: v for k, v in raw["hand"]["fingers"].items() if k in fingers}
    if tf is not None:
        raw["hand"]["tf"] = float(tf)
    return OmegaConf.create(raw)
