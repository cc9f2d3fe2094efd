"""`python -m caveswarm`: the same command as `caveswarm`."""

from caveswarm.cli import main

if __name__ == "__main__":
    main()
