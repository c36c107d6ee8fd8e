"""Mark-making techniques the media share: brush strokes (:mod:`.brush`), hatching (:mod:`.hatching`) along an
orientation field (:mod:`.flow`), Kuwahara smoothing (:mod:`.kuwahara`) and common image helpers (:mod:`.common`)."""
