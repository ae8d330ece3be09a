"""The optimisation: the CasADi–Pinocchio bridge (`bridge`), how the gait is discretised (`transcription`,
`channels`, `points`), what it must satisfy (`constraints`), what it minimises (`costs`), where it starts
(`warmstart`), and the NLP that puts them together (`problem`)."""
