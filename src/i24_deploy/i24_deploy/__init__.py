"""The i24 graph across hosts: deployment files, host plans, the instrument's assignment."""
