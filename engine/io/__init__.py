"""Files in and out: images (:mod:`.images`, read and encoded a strip of rows at a time, written atomically) and
multilayer OpenEXR (:mod:`.exr`)."""
