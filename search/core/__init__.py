"""Generic layers of search, shared by every model kind: errors, search options, goals, action
checks, the query engine and its protocols, and opening a source file by its content."""
