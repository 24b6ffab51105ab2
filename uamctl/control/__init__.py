"""Flight-control laws as pure objects (see ``uamctl.control.types`` for the contracts).

Position laws (``gftsmc``, ``ftsmc``, ``smc``, ``pid``), attitude laws (``iohtc``, ``ttc``,
``pid``, ``bsc``, ``ibssmc``), the acceleration → thrust/attitude conversion (``thrust``), the
attitude → PX4 body-rate conversion (``rate_command``), generalized-coordinate laws
(``generalized``) and the registry by name (``registry``). Importing this package has no side
effects and imports no law module.
"""
