"""Opening a study's database (an SQLAlchemy URL, ``sqlite:///<sweep_dir>/study.db`` by default) for Optuna.

Optuna 2.10 (the line hydra-optuna-sweeper supports) records its schema version with Alembic on a connection that
SQLAlchemy 2 never commits, so a fresh database fails its own version check (``assert version is not None``).
Here the tables are created and the version stamped in one committed transaction first; Optuna then finds a
database at its head revision. On a database that already has its version this is a read and nothing more.
"""

from __future__ import annotations

import logging
from pathlib import Path

import optuna
import sqlalchemy
from optuna.storages import RDBStorage
from optuna.storages._rdb import models


def _alembic_script():
    from alembic.config import Config
    from alembic.script import ScriptDirectory

    here = Path(optuna.storages._rdb.__file__).parent
    cfg = Config(str(here / "alembic.ini"))
    cfg.set_main_option("script_location", str(here / "alembic"))
    return ScriptDirectory.from_config(cfg)


def open_storage(url: str) -> RDBStorage:
    """Optuna's RDB storage at ``url``, the schema created and stamped first where it is not yet."""
    logging.getLogger("alembic").setLevel(logging.WARNING)  # its INFO lines (one per plugin) would flood the log
    from alembic.migration import MigrationContext

    engine = sqlalchemy.create_engine(url)
    try:
        with engine.begin() as conn:
            context = MigrationContext.configure(conn)
            if context.get_current_revision() is None:
                models.BaseModel.metadata.create_all(conn)
                context.stamp(_alembic_script(), "head")
    finally:
        engine.dispose()
    return RDBStorage(url)
