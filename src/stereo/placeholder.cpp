// placeholder until the stereo module lands
