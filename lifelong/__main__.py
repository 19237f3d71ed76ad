"""``python -m lifelong`` runs the command line, as the ``lifelong`` script does."""

from lifelong.cli.main import app

app(prog_name="lifelong")
