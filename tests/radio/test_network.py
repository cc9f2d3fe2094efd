"""Link graph, routes (against networkx), weak points, and store-and-forward transport."""

from __future__ import annotations

from collections.abc import Callable

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from caveswarm.errors import ConfigError
from caveswarm.radio.links import Links, disk_los
from caveswarm.radio.network import (
    HOP_TIEBREAK,
    Transport,
    articulation_points,
    components,
    cut_off_counts,
    routes_to_base,
    to_networkx,
)


def make_links(n: int, edges: list[tuple[int, int]], quality: list[float] | None = None) -> Links:
    e = sorted({(min(a, b), max(a, b)) for a, b in edges if a != b})
    pairs = np.array(e, np.int64).reshape(-1, 2)
    m = pairs.shape[0]
    q = np.ones(m) if quality is None else np.asarray(quality[:m], float)
    return Links(n, pairs, np.ones(m), np.ones(m, bool), q, np.full(m, 1e6), np.zeros(m))


@st.composite
def graphs(draw, max_n: int = 14):
    n = draw(st.integers(1, max_n))
    edges = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=3 * n))
    links = make_links(n, edges)
    q = draw(st.lists(st.floats(0.05, 1.0), min_size=links.n_links, max_size=links.n_links))
    return make_links(n, edges, q)


def _nx(links: Links, weight: bool) -> nx.Graph:
    g = nx.Graph()
    g.add_nodes_from(range(links.n_nodes))
    for (a, b), q in zip(links.pairs.tolist(), links.quality, strict=True):
        g.add_edge(a, b, w=-np.log(q) + HOP_TIEBREAK if weight else 1.0)
    return g


@settings(max_examples=80, deadline=None)
@given(links=graphs(), data=st.data())
def test_routes_equal_networkx(links, data):
    base = data.draw(st.integers(0, links.n_nodes - 1))
    for metric, weighted in (("hops", False), ("quality", True)):
        r = routes_to_base(links, base, metric)
        g = _nx(links, weighted)
        want = nx.single_source_dijkstra_path_length(g, base, weight="w")
        for v in range(links.n_nodes):
            if v not in want:
                assert r.hops[v] == -1 and r.next_hop[v] == -1 and np.isinf(r.cost[v])
                continue
            assert r.cost[v] == pytest.approx(want[v], rel=1e-9, abs=1e-12)
            path = r.path(v)
            assert path[0] == v and path[-1] == base
            assert len(path) - 1 == r.hops[v]
            # the route is made of real links and its cost is the shortest
            assert all(g.has_edge(a, b) for a, b in zip(path, path[1:], strict=False))
            cost = sum(g[a][b]["w"] for a, b in zip(path, path[1:], strict=False))
            assert cost == pytest.approx(want[v], rel=1e-9, abs=1e-12)
        if metric == "hops":
            hops = nx.single_source_shortest_path_length(g, base)
            assert all(r.hops[v] == hops[v] for v in hops)


@settings(max_examples=80, deadline=None)
@given(links=graphs(), data=st.data())
def test_components_and_weak_points_equal_networkx(links, data):
    g = _nx(links, False)
    n, labels = components(links)
    assert n == nx.number_connected_components(g)
    for comp in nx.connected_components(g):
        assert len({labels[v] for v in comp}) == 1
    ap = articulation_points(links)
    assert set(np.flatnonzero(ap).tolist()) == set(nx.articulation_points(g))
    base = data.draw(st.integers(0, links.n_nodes - 1))
    cut = cut_off_counts(links, base)
    reach = nx.node_connected_component(g, base)
    for v in range(links.n_nodes):
        if v == base:
            assert cut[v] == len(reach) - 1
            continue
        h = g.copy()
        h.remove_node(v)
        still = nx.node_connected_component(h, base)
        expected = len(reach - still - {v}) if v in reach else 0
        assert cut[v] == expected


def test_chain_weak_points():
    links = make_links(5, [(0, 1), (1, 2), (2, 3), (3, 4), (1, 3)])
    assert cut_off_counts(links, 0).tolist() == [4, 3, 0, 1, 0]
    assert articulation_points(links).tolist() == [False, True, False, True, False]


def test_to_networkx_carries_attributes():
    pos = np.zeros((4, 3))
    pos[:, 0] = [0.0, 20.0, 40.0, 100.0]
    links = disk_los(pos, None)
    r = routes_to_base(links)
    g = to_networkx(links, pos, r)
    assert set(g.edges) == {(0, 1), (1, 2)}
    assert g.edges[0, 1]["dist_m"] == 20.0 and g.edges[1, 2]["quality"] == 1.0
    assert g.nodes[2]["hops"] == 2 and g.nodes[3]["hops"] == -1 and g.nodes[1]["pos"][0] == 20.0


def test_failed_base_reaches_nobody():
    links = make_links(3, [(0, 1), (1, 2)])
    r = routes_to_base(links, 0, alive=np.array([False, True, True]))
    assert (r.hops == -1).all()
    with pytest.raises(ConfigError):
        routes_to_base(links, 5)
    with pytest.raises(ConfigError):
        routes_to_base(links, 0, "shortest")


# ---- transport --------------------------------------------------------------------------------


def chain(n: int, gap_m: float = 25.0) -> np.ndarray:
    pos = np.zeros((n, 3))
    pos[:, 0] = np.arange(n) * gap_m
    return pos


def test_chain_throughput_latency_and_multi_hop():
    pos = chain(6)
    links = disk_los(pos, None, rate_bps=8000.0)  # 1000 bytes/s per link
    r = routes_to_base(links)
    tr = Transport(6, 10_000)
    tr.generate(5, 2500, t_s=0.0)
    tr.step(links, r, 0.0, 1.0)
    # 1000 bytes crossed all five hops in one interval
    assert tr.delivered_bytes == 1000
    tr.step(links, r, 1.0, 1.0)
    tr.step(links, r, 2.0, 1.0)
    d = tr.delivered()
    assert d["bytes"].sum() == 2500 and tr.buffered_bytes == 0
    assert d["delivered_s"].tolist() == [1.0, 2.0, 3.0]
    assert (d["delivered_s"] - d["created_s"]).max() == 3.0
    assert tr.conserved()


def test_link_capacity_is_shared():
    # two sources behind one link: together they get that link's capacity, oldest data first
    pos = np.array([[0, 0, 0], [20, 0, 0], [40, 5, 0], [40, -5, 0]], float)
    links = disk_los(pos, None, rate_bps=8000.0)
    r = routes_to_base(links)
    assert r.next_hop[2] == 1 and r.next_hop[3] == 1
    tr = Transport(4, 10_000)
    tr.generate(3, 800, t_s=0.0)
    tr.generate(2, 800, t_s=0.5)
    tr.step(links, r, 1.0, 1.0)
    d = tr.delivered()
    assert d["bytes"].sum() == 1000
    assert d["bytes"][d["src"] == 3].sum() == 800  # the older message goes first
    # downlink shares the same links, and goes first
    tr.generate(0, 600, t_s=2.0, dst=3)
    tr.step(links, r, 2.0, 1.0)
    d = tr.delivered()
    assert d["bytes"][d["dst"] == 3].sum() == 600
    assert d["bytes"][d["dst"] == 0].sum() == 1000 + 400
    assert tr.conserved()


def test_backpressure_and_buffer_full():
    pos = chain(3)
    links = disk_los(pos, None, rate_bps=80_000.0)  # 10 kB/s
    r = routes_to_base(links)
    tr = Transport(3, np.array([0, 300, 5000]))
    ids = tr.generate(2, [4000, 2000], t_s=0.0)
    assert ids[0] >= 0 and ids[1] == -1
    assert tr.dropped_bytes["buffer_full"] == 2000
    links_cut = disk_los(pos, None, rate_bps=80_000.0, alive=np.array([True, True, True]))
    tr.step(links_cut, r, 0.0, 0.1)  # 1000 bytes per link: relay 1 forwards what it holds
    assert tr.buffered().tolist()[1] <= 300
    assert tr.dropped_bytes["buffer_full"] == 2000  # relays never drop: they refuse
    # a relay takes in no more than its free buffer within an interval (it receives before it
    # forwards), so the 300-byte relay throttles the chain to 300 bytes per interval
    assert tr.delivered_bytes == 300
    for k in range(1, 14):
        tr.step(links, r, 0.1 * k, 0.1)
        assert tr.buffered()[1] <= 300
    assert tr.delivered_bytes == 4000 and tr.conserved()


def test_failure_drops_buffers_and_reroutes():
    pos = np.array([[0, 0, 0], [20, 0, 0], [20, 10, 0], [40, 0, 0]], float)
    tr = Transport(4, 10_000)
    tr.generate([1, 3], [100, 700], 0.0)
    tr.generate(0, 50, 0.0, dst=1)
    tr.fail(1)
    assert tr.dropped_bytes["node_failed"] == 100
    assert tr.dropped_bytes["destination_failed"] == 50
    links = disk_los(pos, None, alive=tr.alive)
    r = routes_to_base(links, alive=tr.alive)
    assert r.path(3) == [3, 2, 0]
    tr.step(links, r, 0.0, 1.0)
    assert tr.delivered_bytes == 700 and tr.conserved()
    # routes through a failed node are refused
    with pytest.raises(ConfigError):
        tr.step(disk_los(pos, None), routes_to_base(disk_los(pos, None)), 1.0, 1.0)
    assert tr.generate(1, 10, 1.0)[0] == -1 and tr.conserved()


def test_disconnected_data_waits():
    pos = chain(3, gap_m=40.0)
    links = disk_los(pos, None)
    r = routes_to_base(links)
    tr = Transport(3, 10_000)
    tr.generate(2, 500, 0.0)
    tr.step(links, r, 0.0, 10.0)
    assert tr.delivered_bytes == 0 and tr.buffered().tolist() == [0, 0, 500]
    pos[2, 0] = 25.0
    links = disk_los(pos, None)
    tr.step(links, routes_to_base(links), 10.0, 1.0)
    assert tr.delivered_bytes == 500


@st.composite
def traffic(draw):
    n = draw(st.integers(2, 10))
    pos = np.array(
        draw(
            st.lists(
                st.tuples(st.floats(0, 80), st.floats(0, 20), st.just(0.0)), min_size=n, max_size=n
            )
        )
    )
    buf = draw(st.lists(st.integers(0, 3000), min_size=n, max_size=n))
    ops = draw(
        st.lists(
            st.one_of(
                st.tuples(
                    st.just("gen"),
                    st.integers(0, n - 1),
                    st.integers(0, 2500),
                    st.integers(0, n - 1),
                ),
                st.tuples(st.just("step"), st.floats(0.0, 0.5)),
                st.tuples(st.just("down"), st.integers(0, 2500), st.integers(1, n - 1)),
                st.tuples(st.just("fail"), st.integers(1, n - 1)),
                st.tuples(st.just("move"), st.integers(0, n - 1), st.floats(0, 80)),
            ),
            max_size=30,
        )
    )
    rate = draw(st.sampled_from([8_000.0, 80_000.0, 1e6]))
    metric = draw(st.sampled_from(["hops", "quality"]))
    return pos, buf, ops, rate, metric


@settings(max_examples=150, deadline=None)
@given(case=traffic())
def test_bytes_conserved_under_random_traffic(case):
    pos, buf, ops, rate, metric = case
    n = pos.shape[0]
    tr = Transport(n, np.array(buf))
    t = 0.0
    sizes = {}
    for op in ops:
        if op[0] == "gen":
            _, src, nb, dst = op
            down = dst != 0 and src == 0
            ids = tr.generate(src, nb, t, dst=dst if down else None)
            sizes[int(ids[0])] = nb
        elif op[0] == "down":
            ids = tr.generate(0, op[1], t, dst=op[2])
            sizes[int(ids[0])] = op[1]
        elif op[0] == "step":
            links = disk_los(pos, None, rate_bps=rate, alive=tr.alive)
            tr.step(links, routes_to_base(links, 0, metric, alive=tr.alive), t, op[1])
            t += op[1]
        elif op[0] == "fail":
            tr.fail(op[1])
        else:
            pos[op[1], 0] = op[2]
        assert tr.conserved(), tr.ledger()
        held = tr.buffered()
        assert (held[1:] <= np.array(buf)[1:]).all()
        assert (held[~tr.alive] == 0).all()
    d = tr.delivered()
    assert (d["delivered_s"] >= d["created_s"]).all()
    for mid in np.unique(d["msg_id"]):
        assert d["bytes"][d["msg_id"] == mid].sum() <= sizes[int(mid)]
    up = d["dst"] == 0
    assert d["bytes"][up].sum() + d["bytes"][~up].sum() == tr.delivered_bytes


def test_transport_bad_input():
    with pytest.raises(ConfigError):
        Transport(0, 10)
    with pytest.raises(ConfigError):
        Transport(3, -1)
    tr = Transport(3, 100)
    with pytest.raises(ConfigError):
        tr.generate(7, 10, 0.0)
    with pytest.raises(ConfigError):
        tr.generate(1, 1.5, 0.0)
    with pytest.raises(ConfigError):
        tr.generate(1, -1, 0.0)
    # links naming nodes the graph does not have: refused before any compiled loop reads them
    bad = make_links(3, [(0, 1)])
    bad = Links(3, np.array([[0, 5]]), bad.dist_m, bad.los, bad.quality, bad.rate_bps)
    with pytest.raises(ConfigError, match="radio.links.pairs"):
        routes_to_base(bad)
    tr.generate(1, 10, 0.0)
    with pytest.raises(ConfigError, match="radio.links.pairs"):
        tr.step(bad, routes_to_base(make_links(3, [(0, 1)])), 0.0, 1.0)


@st.composite
def graph_traffic(draw):
    n = draw(st.integers(3, 9))
    nets = []
    for _ in range(draw(st.integers(1, 3))):
        edges = draw(
            st.lists(
                st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)),
                min_size=n - 1,
                max_size=3 * n,
            )
        )
        m = make_links(n, edges).n_links
        q = draw(st.lists(st.floats(0.05, 1.0), min_size=m, max_size=m))
        nets.append(make_links(n, edges, q))
    buf = draw(st.lists(st.sampled_from([0, 100, 1000, 20_000]), min_size=n, max_size=n))
    # rounds of traffic, each ending with a transport interval
    rounds = draw(
        st.lists(
            st.tuples(
                st.lists(
                    st.tuples(
                        st.integers(1, n - 1),
                        st.integers(0, 5000),
                        st.one_of(
                            st.none(), st.integers(0, n - 1)
                        ),  # to the base, or robot to robot
                    ),
                    max_size=4,
                ),
                st.lists(st.tuples(st.integers(0, 800), st.integers(1, n - 1)), max_size=2),
                st.one_of(st.none(), st.integers(1, n - 1)),
                st.integers(0, len(nets) - 1),
                st.floats(0.001, 0.05),
            ),
            min_size=2,
            max_size=12,
        )
    )
    return nets, buf, rounds


def run_rounds(case: tuple, metric: str = "hops", check: Callable | None = None) -> Transport:
    """Play a `graph_traffic` case; `check(tr)` runs after every interval."""
    nets, buf, rounds = case
    n = nets[0].n_nodes
    tr = Transport(n, np.array(buf))
    t = 0.0
    for gens, downs, fail, k, dt in rounds:
        for src, nb, dst in gens:
            tr.generate(src, nb, t, dst=dst)
        for nb, dst in downs:
            tr.generate(0, nb, t, dst=dst)
        if fail is not None:
            tr.fail(fail)
        net = nets[k]
        ok = tr.alive[net.pairs].all(axis=1)
        live = Links(
            n,
            *(
                a[ok]
                for a in (net.pairs, net.dist_m, net.los, net.quality, net.rate_bps, net.snr_db)
            ),
        )
        tr.step(live, routes_to_base(live, 0, metric, alive=tr.alive), t, dt)
        t += dt
        if check is not None:
            check(tr)
    return tr


@settings(max_examples=200, deadline=None)
@given(case=graph_traffic(), metric=st.sampled_from(["hops", "quality"]))
def test_bytes_conserved_on_random_graphs_with_uneven_links(case, metric):
    # uneven link qualities make some relays receive faster than they can forward: the case
    # where buffer limits and back-pressure matter
    cap = np.array(case[1])

    def check(tr: Transport) -> None:
        assert tr.conserved(), tr.ledger()
        assert (tr.buffered()[1:] <= cap[1:]).all()
        assert (tr.buffered()[~tr.alive] == 0).all()

    run_rounds(case, metric, check)


def test_waves_serve_the_relay_queue_first_and_split_at_a_full_receiver():
    # chain 0 - 1 - 2, 1000 B per link per interval, 1000 B buffers. The relay holds A (600 B,
    # older); the source sends B (800 B). Wave 1: A leaves the relay for the base while B
    # enters the relay, but only the 400 B the relay had free at the start of the wave (it
    # receives before it forwards): B splits. Wave 2: B's part at the relay goes on to the
    # base within the 400 B left on that link; the rest of B waits at the source.
    links = disk_los(np.array([[0, 0, 0], [20, 0, 0], [40, 0, 0]], float), None,
                     rate_bps=8000.0)  # fmt: skip
    r = routes_to_base(links)
    tr = Transport(3, 1000)
    tr.generate(1, 600, t_s=0.0)
    tr.generate(2, 800, t_s=0.5)
    tr.step(links, r, 1.0, 1.0)
    d = tr.delivered()
    assert d["msg_id"].tolist() == [0, 1] and d["bytes"].tolist() == [600, 400]
    assert d["delivered_s"].tolist() == [2.0, 2.0] and d["created_s"].tolist() == [0.0, 0.5]
    assert tr.buffered().tolist() == [0, 0, 400] and tr.conserved()
    tr.step(links, r, 2.0, 1.0)
    assert tr.buffered().tolist() == [0, 0, 0] and tr.delivered()["bytes"].tolist()[-1] == 400


def test_robot_to_robot_goes_up_to_the_branch_then_down():
    # 0 - 1, and two robots 2 and 3 each linked to 1 only
    links = make_links(4, [(0, 1), (1, 2), (1, 3)])
    r = routes_to_base(links)
    tr = Transport(4, 10_000)
    tr.generate(2, 500, 0.0, dst=3)
    tr.step(links, r, 0.0, 1.0)
    assert tr.buffered().tolist() == [0, 500, 0, 0]  # climbed to the common relay
    tr.step(links, r, 1.0, 1.0)
    d = tr.delivered()
    assert d["dst"].tolist() == [3] and d["bytes"].tolist() == [500] and tr.conserved()


@settings(max_examples=80, deadline=None)
@given(links=graphs(), data=st.data())
def test_fewest_hop_ties_go_to_the_lowest_index_neighbour(links, data):
    base = data.draw(st.integers(0, links.n_nodes - 1))
    r = routes_to_base(links, base)
    g = _nx(links, False)
    depth = nx.single_source_shortest_path_length(g, base)
    for v, d in depth.items():
        if v != base:
            assert r.next_hop[v] == min(u for u in g[v] if depth.get(u) == d - 1)
