"""Service logic behind the thin route handlers (database + file store + broker)."""
