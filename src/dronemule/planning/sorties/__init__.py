"""Plans that fit the battery: the split into sorties, the VRP start and the fleet assignment."""
