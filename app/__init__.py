"""The disasm REST service (FastAPI). Planning itself runs in ``worker`` processes, never here."""
