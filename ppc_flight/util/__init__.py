"""Small shared utilities: atomic files, JSON-lines logs, progress output."""
