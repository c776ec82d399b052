"""`clutch-sim`, the command line: `main` dispatches to one module per subcommand."""
