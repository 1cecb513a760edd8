"""Studies: a grid of cases in a TOML file (``grid``) and the sweep that runs it on local
processes or a dask cluster, as a tree of stored preparation stages (``sweep``).

May import everything of demcore but the CLI.
"""
