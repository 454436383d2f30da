"""The run layer: the one scan core, flags -> messages, pure rollouts and vmapped batches (no I/O)."""
