"""The local-level planner of Sahawneh and Beard (2017). numpy and scipy only."""
