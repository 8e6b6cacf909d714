"""The simulator backends: one package per simulator, each serving every kind of run (qaccel.backends.base)."""
