"""The muscle model, apart from any numerical method: the design (:mod:`.design`), the fiber law
(:mod:`.fiber`), the model spec (:mod:`.spec`), the energy and its derivatives (:mod:`.energy`),
the exact straight-fiber reference (:mod:`.reference`) and the vented muscle's stiffness
(:mod:`.vented`)."""
