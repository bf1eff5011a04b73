// placeholder until the eval module lands
