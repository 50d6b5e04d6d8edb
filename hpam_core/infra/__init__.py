"""Infrastructure under everything else: atomic file writes (:mod:`.atomic`), the cache directory
(:mod:`.cachedir`), where many solves run (:mod:`.executors`, :mod:`.pool`), single-threaded BLAS
(:mod:`.blas`) and plain-text tables (:mod:`.text`). Imports nothing of the rest of hpam_core."""
