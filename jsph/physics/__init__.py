"""Physics terms, each written for one pair of particles and lifted with vmap (see pairs.pair_sum)."""
