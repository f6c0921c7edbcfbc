"""Small shared utilities: validated configuration dataclasses (``validation``), atomic files,
JSON-lines logs and checked output paths (``io``), progress bars (``progress``, on tqdm), memory
bounds (``memory`` for counts, ``spacing`` for spacings), a pipe-only process pool (``procpool``)
and Ctrl-C around compiled code (``interrupts``)."""
