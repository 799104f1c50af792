"""The paper: its printed numbers and tables (numbers), the figures (figures), the Markdown the reports
are written with (markdown).

Imports every layer below; only the CLIs (twin.reproduce, the scripts) import it."""
