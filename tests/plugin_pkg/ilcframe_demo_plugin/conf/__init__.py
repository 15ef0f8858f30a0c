"""The package's config directory: add it with ``hydra.searchpath=[pkg://ilcframe_demo_plugin.conf]``."""
