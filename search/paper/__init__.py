"""The paper's discrete causal network (Diehl & Ramirez-Amaro): its learning configuration,
learning, model, state space, inference, Algorithms 1 and 2, explanations, lookup tables,
batch answers, held-out choice and figure."""
