"""The simulator link, controller side: the TCP client of PX4's simulator API, its watch (a lost
link, a new simulation), sensor decoding, calibration corrections and injected sensor faults."""
