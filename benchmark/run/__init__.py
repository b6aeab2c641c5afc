"""Running a scenario: its schema, checks and design (:mod:`.scenario`, :mod:`.checks`),
the runner and its executors (:mod:`.runner`, :mod:`.ray_executor`), one cell's training
(:mod:`.training`), the one episode loop (:mod:`.episode`), the evaluation protocol
(:mod:`.evaluation`) and an A1 episode rendered from a run (:mod:`.video`)."""
