"""normbot: shared foundations used by every package (errors, atomic files).

This tiny package is a leaf: `knowledge`, `perception`, `dialogue` and `agent` may all import it,
and it imports none of them, so the one-way import rule of the design guide still holds.
"""

__version__ = "0.1.0"
