"""The run loop: jitted scan chunks (``chunk``) driven from the host (``driver``)."""
