"""Pictures of muscles: the paper's figures (:mod:`.figures`), fiber shapes for drawing
(:mod:`.shapes`), the surface and braid geometry (:mod:`.geometry`) and Rerun recordings
(:mod:`.recording`)."""
