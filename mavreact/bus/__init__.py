"""The zenoh fleet plane: many vehicles, many ground tools, many machines.

- :mod:`.keys` key expressions (contract), :mod:`.session` opening/closing sessions,
- :mod:`.vehicle_bus` the vehicle's bus link, :mod:`.ground_link` a mavutil-like ground
  connection, :mod:`.discovery` liveliness-based fleet discovery,
- :mod:`.router` / :mod:`.bridge` the ``mavreact router`` and ``mavreact bridge`` processes,
- ``security.md`` and ``examples/`` TLS, user/password and access control.

Importing this package does not import zenoh; the modules do, inside functions.

May import: ``mavreact.dashboard`` (the fleet dashboard), ``mavreact.vehicle`` (the link interface
the vehicle's bus link implements) and ``sitl``'s client API.
And the shared modules (``mavreact.contract``, ``errors``, ``processes``, ``atomic_file``,
``out_dir``, ``controller_option``, ``sampled_csv``, ``input_file``, ``log_file``) and ``mavreact.protocol`` (what both ends of a
link share).
"""
