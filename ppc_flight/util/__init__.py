"""Small shared utilities: validated configuration dataclasses (``validation``), atomic files and
JSON-lines logs (``io``), progress output (``progress``)."""
