"""Imported first by the experiments that time runs: their compiles are part of what they measure, so the persistent
compilation cache (on by default for users since session 19, ``jsph/compile_cache.py``) stays off unless the caller
set ``JSPH_COMPILE_CACHE`` (``time_to_first_step.py`` sets its own); the subprocesses they start inherit it."""

import os

os.environ.setdefault("JSPH_COMPILE_CACHE", "0")
