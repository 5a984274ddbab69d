"""Runs and their execution: plans for collecting demos, learning and transferring rewards
(collect.py, learn.py, transfer.py; checks.py: what every run checks first), the paper's tables
as runs (studies.py, reproduce.py), sweeps, named variants, and the backends that execute them
(serial, side by side, Ray)."""
