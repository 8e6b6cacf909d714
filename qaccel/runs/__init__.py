"""The kinds of run (docs/spec.md sections 8, 9, 9.7, 10.4): each runs on a backend of qaccel.backends and is checked against the model."""
