"""What runs graphs for a user: the ``mixmedia`` command (:mod:`.cli`), one photo into another (:mod:`.rendering`),
batches on a loop or a Dask cluster (:mod:`.batch`), sequences and videos coherent in time (:mod:`.sequence`), contact
sheets and design galleries (:mod:`.gallery`), and the compiling of every kernel once (:mod:`.precompile`)."""
