"""Configuration: the service's one settings object (``settings``: flags, ``FACING_*`` variables,
defaults, presets, nested by concern) and its reference table (``settings_doc`` writes
``docs/settings.md``). May import the perception room (each detector's settings live with the
detector, in its registry) and ``facing.core``; every room above it reads its groups.
"""
