"""The safety design: F and P from the LMI (:mod:`.design`) and the rewards and the
Theorem 5.3 test built on it (:mod:`.rewards`)."""
