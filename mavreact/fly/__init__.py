"""``mavreact fly``: from a mission file to a flown, logged and reported mission."""
