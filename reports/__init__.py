"""Reading results: statistics with confidence intervals, figures, HTML and CSV."""
