"""The artefact registry: the SQLite index (core.py, index.py) over artefact folders whose own
files describe them (artefacts.py), their upkeep and rebuilding (upkeep.py, reindex.py), the
shipped read-only layers (shipped.py), stored policies and run checkpoints."""
