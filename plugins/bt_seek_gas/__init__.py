"""bt-seek's gas plume: Farrell et al. (2002)'s filament model, for the sim world and the batch engine alike."""
