"""The painted levels laid over one another: Poisson fusion in stages (:mod:`.fuse`), the blend slider's ramp
(:mod:`.blend`) and the compiled per-pixel loops behind the interactive sliders (:mod:`.pixel_kernels`)."""
