"""The trajectory library over a crane's operating envelope, one module per job.

* :mod:`.build` computes the store (``cranectl library``);
* :mod:`.read` reads it (:class:`~.read.Library`: interpolated commands, breakpoint tables);
* :mod:`.check` checks it off the grid (``cranectl library-check``).
"""
