"""ilcframe_demo_plugin: an experiment offered to ilcframe by another package (see its pyproject.toml)."""
