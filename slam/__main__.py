"""`python -m slam` runs the `hulidar` command."""

from slam.cli import main

main()
