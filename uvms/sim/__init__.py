"""The closed loop: per-robot assembly, the compiled step, integration and the log."""
