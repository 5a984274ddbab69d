"""The names of what ``report`` draws, for the CLI's checks and help (importing no plotting)."""

#: the figures drawn for a whole table (``report --figure NAME --table T``): a panel or line per column
TABLE_FIGURES = ("reward", "rollouts", "curves", "probes")
#: the figures of one reward or transfer (``report --figure NAME --reward ID``)
FIGURES = ("reward", "rollouts", "curves", "frames")
