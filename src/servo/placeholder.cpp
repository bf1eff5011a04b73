// placeholder until the servo module lands
