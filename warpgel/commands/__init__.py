"""Command-line verbs: each module defines register(subparsers) and sets func=run."""
