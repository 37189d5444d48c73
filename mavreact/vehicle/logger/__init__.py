"""PX4's logger: the on-board ULog flight log and the law's own CSV log."""
