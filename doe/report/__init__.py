"""The study report: tables, figures and the Markdown/HTML document."""
