"""OR-Tools' routing solver on a multi-base multiple TSP: the peer of our stage 2 in
`cargo bench -p uavmp-experiments --bench peer_assign` (docs/benchmarks.md "Peer: OR-Tools").

Reads one instance as JSON on stdin: {"lambda": λ, "matrices": one per UAV, each (n+1) rows
of n+1 costs (null: forbidden), node n being the UAV's base (its entry when leaving, its
exit when arriving), "time_limit_s": s, "span_coefficient": c}. The objective is ours,
λ·Σ route costs + (1 − λ)·the longest route: arc costs weigh λ and OR-Tools' global span
cost 1 − λ (in steps of 1/WEIGHT). With λ = 0 (the min-max mTSP) the arcs weigh 1 and the span c, OR-Tools' own
way to a min-max objective (arcs of weight 0 leave its search without a guide). Costs are
scaled by SCALE and rounded (the solver needs integers); a forbidden arc costs more than
any route of allowed arcs.
Writes {"routes": per UAV the targets in order (null when no solution), "solve_s": wall
time of the solve call, "status": OR-Tools' status name} on stdout.
"""
import json
import sys
import time

from ortools.constraint_solver import pywrapcp, routing_enums_pb2

SCALE = 1000
WEIGHT = 10**4


def main():
    inst = json.load(sys.stdin)
    lam = float(inst["lambda"])
    mats = inst["matrices"]
    m = len(mats)
    n = len(mats[0]) - 1
    finite = [int(round(c * SCALE)) for mat in mats for row in mat for c in row if c is not None]
    forbidden = (n + 1) * max(finite + [1]) + 1
    ints = [
        [[forbidden if c is None else int(round(c * SCALE)) for c in row] for row in mat]
        for mat in mats
    ]
    arc_w, span_w = round(lam * WEIGHT), round((1 - lam) * WEIGHT)
    if arc_w == 0:
        arc_w, span_w = WEIGHT, round(float(inst.get("span_coefficient", 100)) * WEIGHT)
    # Nodes: the n targets, then each UAV's start (n + v) and end (n + m + v).
    starts = [n + v for v in range(m)]
    ends = [n + m + v for v in range(m)]
    manager = pywrapcp.RoutingIndexManager(n + 2 * m, m, starts, ends)
    routing = pywrapcp.RoutingModel(manager)

    nodes = n + 2 * m
    # The costs as matrices over all nodes, evaluated in OR-Tools' C++ (a Python callback
    # per arc would cost OR-Tools most of its time); one matrix for all UAVs when their
    # costs are the same (the min-max mTSP), which lets its search treat them alike.
    def full(mat, w):
        return [[w * mat[min(a, n)][min(b, n)] for b in range(nodes)] for a in range(nodes)]

    same = all(mat == ints[0] for mat in ints)
    kinds = [ints[0]] if same else ints
    transits = [routing.RegisterTransitMatrix(full(mat, 1)) for mat in kinds]
    costs = [routing.RegisterTransitMatrix(full(mat, arc_w)) for mat in kinds]
    if same:
        routing.SetArcCostEvaluatorOfAllVehicles(costs[0])
        routing.AddDimension(transits[0], 0, forbidden * (n + 2), True, "cost")
    else:
        for v in range(m):
            routing.SetArcCostEvaluatorOfVehicle(costs[v], v)
        routing.AddDimensionWithVehicleTransits(
            transits, 0, forbidden * (n + 2), True, "cost"
        )
    routing.GetDimensionOrDie("cost").SetGlobalSpanCostCoefficient(span_w)
    # An idle UAV still flies from its entry to its exit, and that costs (ours counts it):
    # OR-Tools counts an empty route as free unless told.
    for v in range(m):
        routing.SetVehicleUsedWhenEmpty(True, v)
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
    routes = None
    if sol is not None:
        routes = []
        for v in range(m):
            i, route = sol.Value(routing.NextVar(routing.Start(v))), []
            while not routing.IsEnd(i):
                route.append(manager.IndexToNode(i))
                i = sol.Value(routing.NextVar(i))
            routes.append(route)
    json.dump({"routes": routes, "solve_s": solve_s, "status": status}, sys.stdout)
    print()


if __name__ == "__main__":
    main()
