"""The lookup table of a correction model: the answers of one model under one set of search
options, for every treatment state.

* :mod:`~search.paper.table.memory`: :class:`~search.paper.table.memory.LookupTable` in memory
  and its O(1) queries;
* :mod:`~search.paper.table.formats`: its JSON and binary files;
* :mod:`~search.paper.table.export`: CSV and row-wise JSON for other tools;
* :mod:`~search.paper.table.build`: :func:`~search.paper.table.build.build_table`.
"""
