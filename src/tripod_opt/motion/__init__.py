"""Motion: the phase schedule (`gait`), the sampled trajectory type (`trajectory`), the one assembly of the
full (q, v, a) from trunk and swing joints (`assembly`), LSPB (`lspb`) and the paper's gait (`baseline`)."""
