"""One module per sub-command (see :mod:`eigenbody.cli`)."""
