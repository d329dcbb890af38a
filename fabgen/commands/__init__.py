"""One module per CLI subcommand; each defines ``register(subparsers)`` and keeps heavy imports local."""
