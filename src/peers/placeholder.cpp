// placeholder until the peers module lands
