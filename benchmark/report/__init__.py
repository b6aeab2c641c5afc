"""What a run reports: every metric (:mod:`.metrics`), the results store
(:mod:`.results`), and the tables and plots built from stored data alone
(:mod:`.tables`, :mod:`.plots`)."""
