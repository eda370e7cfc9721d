"""The environment as plain geometry: floors, boxes and their contact surfaces."""
