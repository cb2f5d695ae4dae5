"""``gaitopt sweep``: many solves over a grid of speeds, steps, gaits and configuration values.

- ``axes``: the swept variables from the command line, the grid of points and its chains;
- ``point``: one point's solve (warm from a neighbour, then the other, then cold) and its row;
- ``store``: the results folder (one folder per point, written atomically; the table rebuilt);
- ``schedule``: the chains submitted as dependent tasks to Dask or run in this process;
- ``command``: the ``sweep`` and ``sweep-plot`` commands.
"""
