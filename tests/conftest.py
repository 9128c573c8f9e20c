"""What the suite does not collect: scripts that need the bench extra (pgmpy) to import.

The suite runs with ``--doctest-modules`` (the Examples of bn, search and mjxstack), which
imports every module it finds; ``make_pgmpy_bif.py`` is the script that wrote a reference file
with pgmpy.
"""

collect_ignore = ["bn/make_pgmpy_bif.py"]
