"""The paper's two simulation cases reproduced in one process (``mavreact reproduce``).

``cases`` defines case 1 and case 2, ``run`` flies them in a closed loop with the reactive
law, ``output`` writes the CSV and JSON, ``figures`` the PNG figures.
"""
