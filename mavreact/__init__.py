"""mavreact: MAVLink ground station and SITL bridge for a reactive position controller.

Layout, from the bottom up (each package's ``__init__`` says what it owns and may import;
``tests/unit/test_package_notes.py`` holds the code to it, ``test_import_cycles.py`` keeps
every import pointing one way, ``test_layering.py`` keeps the plant out of the controller):

- shared modules, importable from anywhere: ``contract`` (ports, sysids, GCS identity),
  ``errors`` (UserError / OperationFailed: one line, non-zero exit), ``processes`` (starting and
  stopping child processes), ``atomic_file`` (whole-or-nothing writes), ``out_dir`` (output
  directories checked before the work), ``mavlink_enums``,
  ``signing``, ``controller_option``;
- ``control`` (the paper's laws, pure maths), ``mission`` (items, files, trajectory,
  executor), ``estimation`` (the EKF), ``vehicle`` (the controller process);
- ground side: ``ground`` (MAVLink clients), ``bus`` (the zenoh fleet plane), ``dashboard``,
  ``flightlog``;
- tools: ``launcher`` (``up``'s supervisor of a fleet's processes), ``fly``, ``reproduce``,
  ``compare``, ``analysis``, ``bench``;
- ``commands`` (one module per CLI command) and ``cli``, at the top.

The simulator is the separate package ``sitl``; mavreact talks to it over MAVLink and through
the client API it publishes (``sitl.CLIENT_API``).
"""
__version__ = "0.1.0"
