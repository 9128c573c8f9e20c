"""``python -m search.cli``: the ``stackfix`` command."""

from search.cli import main

main()
