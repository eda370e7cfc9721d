"""The application: the control loop (runner) and live session, the run log, metrics and reports, the CLI."""
