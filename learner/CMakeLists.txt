# learner: the learning core (next issue)
