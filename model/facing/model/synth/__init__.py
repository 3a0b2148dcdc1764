"""Synthetic people: anny bodies, posed and dressed, rendered headless, cut as the service cuts."""
