"""Our balance model: derived geometry nodes (each level's overhang), logistic balance causes,
least-move corrections computed from the action itself (no lookup table), and its held-out
choice and figure."""
