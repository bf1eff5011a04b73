// placeholder until the arm module lands
