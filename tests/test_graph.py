"""pyfc.graph.Graph: validation rules, neighbour lists and slot tables."""
import numpy as np
import pytest

from pyfc.graph import Graph

TRIANGLE = [[0, 1, 1], [1, 0, 1], [1, 1, 0]]


@pytest.mark.parametrize("adjacency, pinning, rule", [
    pytest.param([[0, 1, 1], [1, 0, 1]], [1, 0], "square", id="non-square"),
    pytest.param([0, 1, 1], [1, 0, 0], "square", id="1-d"),
    pytest.param(np.zeros((0, 0)), [], "square", id="empty"),
    pytest.param([[0, 1, 1], [2, 0, 1], [1, 1, 0]], [1, 0, 0], "symmetric", id="asymmetric"),
    pytest.param([[1, 1, 1], [1, 0, 1], [1, 1, 0]], [1, 0, 0], "diagonal", id="self-loop"),
    pytest.param([[0, -1, 1], [-1, 0, 1], [1, 1, 0]], [1, 0, 0], "non-negative", id="negative-weight"),
    pytest.param([[0, np.nan, 1], [np.nan, 0, 1], [1, 1, 0]], [1, 0, 0], "finite", id="nan"),
    pytest.param([[0, np.inf, 1], [np.inf, 0, 1], [1, 1, 0]], [1, 0, 0], "finite", id="inf"),
    pytest.param([[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]], [1, 0, 0, 0], "connected",
                 id="two-components"),
    pytest.param([[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]], [1, 0, 1, 0], "connected",
                 id="two-components-both-pinned"),
    pytest.param([[0, 0], [0, 0]], [1, 1], "connected", id="no-edges"),
    pytest.param(TRIANGLE, [0, 0, 0], "pinned", id="no-pinned-agent"),
    pytest.param(TRIANGLE, [1, 0], "one gain per agent", id="pinning-too-short"),
    pytest.param(TRIANGLE, [1, 0, 0, 0], "one gain per agent", id="pinning-too-long"),
    pytest.param(TRIANGLE, [[1, 0, 0]], "one gain per agent", id="pinning-2d"),
    pytest.param(TRIANGLE, [1, -0.5, 0], ">= 0", id="pinning-negative"),
    pytest.param(TRIANGLE, [1, np.nan, 0], "finite", id="pinning-nan"),
])
def test_rejects_with_the_rule_named(adjacency, pinning, rule):
    with pytest.raises(ValueError, match=rule) as info:
        Graph(adjacency, pinning)
    assert not isinstance(info.value, TypeError)


def test_pinning_message_names_pinning():
    with pytest.raises(ValueError, match="pinning"):
        Graph(TRIANGLE, [1, -1, 0])
    with pytest.raises(ValueError, match="pinning"):
        Graph(TRIANGLE, [1, 0])


@pytest.mark.parametrize("adjacency, pinning", [
    pytest.param([["a", "b"], ["c", "d"]], [1, 0], id="string-adjacency"),
    pytest.param(TRIANGLE, ["x", 0, 0], id="string-pinning"),
    pytest.param([[0, 1], [1, 0, 2]], [1, 0], id="ragged"),
    pytest.param([[0, 1j], [1j, 0]], [1, 0], id="complex"),
    pytest.param({"a": 1}, [1], id="dict"),
])
def test_non_numeric_input_is_a_type_error(adjacency, pinning):
    with pytest.raises(TypeError, match="real numbers"):
        Graph(adjacency, pinning)


def test_accepts_weighted_symmetric_connected_graph():
    # a path 0 - 1 - 2 - 3 with distinct weights plus a chord 0 - 2, agent 3 pinned
    A = [[0.0, 0.5, 2.0, 0.0],
         [0.5, 0.0, 1.5, 0.0],
         [2.0, 1.5, 0.0, 0.25],
         [0.0, 0.0, 0.25, 0.0]]
    g = Graph(A, [0, 0, 0, 0.7])
    assert g.n_agents == 4
    np.testing.assert_array_equal(g.adjacency, A)
    np.testing.assert_array_equal(g.pinning, [0, 0, 0, 0.7])
    assert g.adjacency.dtype == np.float64
    assert g.max_degree == 3
    np.testing.assert_array_equal(g.neighbours(0), [1, 2])
    np.testing.assert_array_equal(g.neighbours(2), [0, 1, 3])
    np.testing.assert_array_equal(g.neighbours(3), [2])


def test_single_pinned_agent_is_a_valid_graph():
    g = Graph([[0]], [1.0])
    assert g.n_agents == 1 and g.max_degree == 0
    idx, w = g.slot_tables()
    np.testing.assert_array_equal(idx, [[-1]])
    np.testing.assert_array_equal(w, [[0.0]])


def test_graph_copies_its_inputs():
    A = np.array(TRIANGLE, dtype=float)
    mu = np.array([1.0, 0, 0])
    g = Graph(A, mu)
    A[0, 1] = A[1, 0] = 0.0
    mu[0] = 0.0
    assert g.adjacency[0, 1] == 1.0 and g.pinning[0] == 1.0


def ring5():
    """Ring 0-1-2-3-4-0; edge (i, i+1 mod 5) has weight i + 1."""
    A = np.zeros((5, 5))
    for i in range(5):
        j = (i + 1) % 5
        A[i, j] = A[j, i] = i + 1
    return Graph(A, [1, 0, 0, 0, 0])


def test_ring_of_five_neighbours():
    g = ring5()
    expected = {0: [1, 4], 1: [0, 2], 2: [1, 3], 3: [2, 4], 4: [0, 3]}
    for i, nb in expected.items():
        got = g.neighbours(i)
        np.testing.assert_array_equal(got, nb)
        assert np.issubdtype(got.dtype, np.integer)
    assert g.max_degree == 2


def test_ring_of_five_slot_tables():
    idx, w = ring5().slot_tables()
    assert idx.shape == (5, 2) and w.shape == (5, 2)
    assert idx.dtype == np.intc  # handed to C as int[]
    np.testing.assert_array_equal(idx, [[1, 4], [0, 2], [1, 3], [2, 4], [0, 3]])
    # weights: a_01 = 1, a_12 = 2, a_23 = 3, a_34 = 4, a_40 = 5
    np.testing.assert_array_equal(w, [[1, 5], [1, 2], [2, 3], [3, 4], [5, 4]])


def test_slot_tables_pad_short_rows_with_minus_one():
    # star: centre 0 with leaves 1, 2, 3 (weights 1, 2, 3)
    A = np.zeros((4, 4))
    for leaf in (1, 2, 3):
        A[0, leaf] = A[leaf, 0] = leaf
    idx, w = Graph(A, [0, 1, 0, 0]).slot_tables()
    np.testing.assert_array_equal(idx, [[1, 2, 3], [0, -1, -1], [0, -1, -1], [0, -1, -1]])
    np.testing.assert_array_equal(w, [[1, 2, 3], [1, 0, 0], [2, 0, 0], [3, 0, 0]])


@pytest.mark.parametrize("adjacency", [
    pytest.param([[0, 1, 0], [1, 0, 1], [0, 1, 0]], id="path-0-1-2"),  # agent 1 is the only way through
    pytest.param([[0, 0, 1], [0, 0, 1], [1, 1, 0]], id="star-at-2"),
    pytest.param([[0, 1, 0, 0], [1, 0, 1, 0], [0, 1, 0, 1], [0, 0, 1, 0]], id="path-of-4"),
])
def test_connectivity_is_found_through_cut_vertices(adjacency):
    """The search must start from agent 0 with nothing else marked seen (a mutation test
    found that marking agent 1 seen at the start went unnoticed)."""
    g = Graph(adjacency, [1] + [0] * (len(adjacency) - 1))
    assert g.n_agents == len(adjacency)
