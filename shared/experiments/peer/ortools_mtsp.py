"""OR-Tools' routing solver on a min-max multiple-TSP: the peer of our stage 2 in
`cargo bench -p uavmp-assign --bench ortools` (docs/benchmarks.md "Peer: OR-Tools").

Reads one instance as JSON on stdin: {"points": [[x, y], ...], "m": salesmen,
"depot": index, "time_limit_s": s, "span_coefficient": c}. Every salesman starts and ends
at the depot; an idle one costs 0. Arc costs are the exact Euclidean distances scaled by
SCALE and rounded (the solver needs integers); the objective is the sum of the arcs plus
c times the longest tour (OR-Tools' global span cost, its way to a min-max objective).
Writes {"longest": the longest tour in exact distances, "tours": [[node, ...], ...],
"solve_s": wall time of the solve call, "status": OR-Tools' status name} on stdout.
"""
import json
import math
import sys
import time

from ortools.constraint_solver import pywrapcp, routing_enums_pb2

SCALE = 1000


def main():
    inst = json.load(sys.stdin)
    pts, m, depot = inst["points"], int(inst["m"]), int(inst["depot"])
    n = len(pts)
    dist = [[math.dist(pts[i], pts[j]) for j in range(n)] for i in range(n)]
    scaled = [[int(round(d * SCALE)) for d in row] for row in dist]
    manager = pywrapcp.RoutingIndexManager(n, m, depot)
    routing = pywrapcp.RoutingModel(manager)

    def arc(i, j):
        return scaled[manager.IndexToNode(i)][manager.IndexToNode(j)]

    transit = routing.RegisterTransitCallback(arc)
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    horizon = sum(max(row) for row in scaled)
    routing.AddDimension(transit, 0, horizon, True, "length")
    routing.GetDimensionOrDie("length").SetGlobalSpanCostCoefficient(
        int(inst.get("span_coefficient", 100))
    )
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = (
        routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    )
    params.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    )
    params.time_limit.FromMilliseconds(int(float(inst["time_limit_s"]) * 1000))
    t0 = time.perf_counter()
    sol = routing.SolveWithParameters(params)
    solve_s = time.perf_counter() - t0
    status = routing_enums_pb2.RoutingSearchStatus.Value.Name(routing.status())
    out = {"status": status, "solve_s": solve_s}
    if sol is None:
        out.update(longest=None, tours=[])
    else:
        tours = []
        for v in range(m):
            i, tour = routing.Start(v), []
            while not routing.IsEnd(i):
                tour.append(manager.IndexToNode(i))
                i = sol.Value(routing.NextVar(i))
            tour.append(manager.IndexToNode(i))
            tours.append(tour)
        lengths = [sum(dist[a][b] for a, b in zip(t, t[1:])) for t in tours]
        out.update(longest=max(lengths), tours=tours)
    json.dump(out, sys.stdout)
    print()


if __name__ == "__main__":
    main()
