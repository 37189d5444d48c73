"""In-process analysis tools: the vectorised batch simulator, the Monte Carlo region of
attraction, and their figures. These may import both ``sitl`` (physics) and ``mavreact``
(controller), which the controller process itself never does."""
