"""YAML documents read with the source position of every value (for file:line:col messages)."""
