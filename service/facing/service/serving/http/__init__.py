"""The HTTP layer: FastAPI routes over the runtime. Errors become status codes only here."""
