"""When a start of a multi-start least-squares search is no longer worth its budget."""


def cannot_overtake(best_cost, budget, window=5):
    """least_squares callback that ends a start once it cannot reach `best_cost` within its
    budget even at its recent pace (the mean decrease over its last `window` iterations, kept
    up to the budget: a converging search slows down). For later starts of a search, which are
    there to find a lower minimum, `best_cost` is the best start's: one that drifts along a
    flat valley (a time constant far beyond the record, degenerate with the elastic term)
    would otherwise spend its whole budget there. For a diverging fit it is a level no useful
    fit stays above. scipy ends the search with status -2 and the point reached."""
    costs = []

    def callback(intermediate_result):      # scipy passes the OptimizeResult by this name
        costs.append(float(intermediate_result.cost))
        k = len(costs)
        if k > window:
            pace = (costs[-1 - window] - costs[-1]) / window
            if costs[-1] - max(pace, 0.0) * (budget - k) > best_cost:
                raise StopIteration

    return callback
