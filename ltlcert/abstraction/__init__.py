"""Grid abstraction of the car into a finite MDP (docs/design.md §12)."""

from ltlcert.abstraction.grid import DEFAULT_ACTIONS, Abstraction, Grid, abstract_car, parse_grid

__all__ = ["Abstraction", "Grid", "DEFAULT_ACTIONS", "abstract_car", "parse_grid"]
