"""The photo split into regions by its level of detail: the detail map (:mod:`.detail`), the Gaussian mixture over it
(:mod:`.mixture`, :mod:`.cluster`) and each level's closing (:mod:`.morphology`)."""
