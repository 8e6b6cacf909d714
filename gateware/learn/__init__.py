"""On-chip learning (docs/spec.md section 9): the learner QLearner, its update datapath, Q memory, row argmax and epsilon schedule, and the eight-learner top."""
