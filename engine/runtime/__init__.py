"""What the algorithms run on: the machine's facts asked portably (:mod:`.machine`), the compiled kernels
(:mod:`.compiled`, numba) and their library built ahead of time (:mod:`.ahead_of_time`), and the memory budget that
bands large images (:mod:`.tiles`)."""
