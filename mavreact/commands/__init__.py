"""One module per sub-command family; see ``mavreact.cli``."""
