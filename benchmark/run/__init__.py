"""Running a scenario: its schema and checks (:mod:`.scenario`), the runner and its
executors (:mod:`.runner`, :mod:`.ray_executor`), one cell's training (:mod:`.training`),
the evaluation protocol (:mod:`.evaluation`) and an A1 episode rendered from a run
(:mod:`.video`)."""
