"""Small shared utilities: validated configuration dataclasses (``validation``), atomic files,
JSON-lines logs and checked output paths (``io``), progress bars (``progress``, on tqdm), memory
bounds for counts and spacings (``memory``), a pipe-only process pool (``procpool``)
and Ctrl-C around compiled code (``interrupts``)."""
