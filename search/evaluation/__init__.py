"""Scoring a policy: the closed loop (predict, correct, re-simulate, score) on data sets or files,
the held-out trade-off every model kind's choice shares, the simulator of a data set's physics,
and how two policies or predictors compare."""
