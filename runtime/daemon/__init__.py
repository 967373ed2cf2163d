"""tether.runtime.daemon: the one process that talks to the controller (tether run)."""
