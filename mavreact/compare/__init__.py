"""``mavreact compare``: several controllers on the same plant and reference, side by side."""
