"""The paper's method, one module per part, each readable against its equations.

config (every hyper-parameter), fql (fuzzy Q-learning over joint actions, Eq 1-3,
11-19, 26), pnn (action prediction, Eq 4-10), rewards (Eq 27-33) and success (what Eq
31's "right action" means), assign (reward assignment, Eq 35), sharing (policy sharing,
Eq 34), credit (how a reward reaches q: the open transitions) and curriculum (the
opponents' order). Imports nothing of host_trainer outside this folder; of the project
only engine_c (the membership functions and field constants the engine uses too).
"""
