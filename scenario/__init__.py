"""Scenario files: the schema (pydantic models), the YAML reader with source positions, the loader and its
cross-checks, authoring advice, the generated field reference, and the scene they describe."""
