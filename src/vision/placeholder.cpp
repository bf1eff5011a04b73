// placeholder until the vision module lands
