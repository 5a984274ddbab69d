"""Runs and their execution: plans for collecting demos, learning and transferring rewards
(pipeline.py, transfer.py), the paper's tables as runs (studies.py, reproduce.py), sweeps, named
variants, and the backends that execute them (serial, side by side, Ray)."""
