"""PX4's commander: arming, the mode state machine, the land detector and the failsafes."""
