"""aldmp.features and statistical generalization (LibraryEntry, load/save_library, Generalizer)."""
import numpy as np
import pytest

import aldmp


def reach(via, samples=201):
    """A 2-D rest-to-rest motion from (0, 0) to (1, 0) through the via point `via`."""
    t = np.linspace(0.0, 1.0, samples)
    u = t**3 * (10 - 15 * t + 6 * t**2)
    bump = np.sin(np.pi * u)
    Y = np.column_stack([u + (via[0] - 0.5) * bump, via[1] * bump])
    return t, Y


@pytest.fixture(scope="module")
def library():
    queries = [np.array([x, y]) for x in (0.3, 0.5, 0.7) for y in (0.2, 0.4)]
    return [(aldmp.fit(*reach(q), basis=15, name=f"via{i}"), q) for i, q in enumerate(queries)]


def test_features(library):
    primitives = [p for p, _ in library]
    table = aldmp.features(primitives)
    assert table.shape == (6, 30)
    np.testing.assert_array_equal(table[2, :15], primitives[2].weights[0])
    np.testing.assert_array_equal(table[2, 15:], primitives[2].weights[1])
    t, Y = reach([0.5, 0.3])
    with pytest.raises(aldmp.Error, match="primitive 1 .* has 2 dofs and 10 basis functions"):
        aldmp.features([primitives[0], aldmp.fit(t, Y, basis=10)])
    with pytest.raises(aldmp.Error, match="kind, basis, gains or scaling differ"):
        aldmp.features([primitives[0], aldmp.fit(t, Y, basis=15, kind="dmp")])
    with pytest.raises(aldmp.Error, match="no primitive"):
        aldmp.features([])


def test_generalizer_reproduces_a_held_out_query(library):
    generalizer = aldmp.Generalizer(library)
    assert generalizer.query_dimension == 2 and generalizer.width > 0
    assert generalizer.in_span([0.5, 0.3]) and not generalizer.in_span([2.0, 2.0])
    query = np.array([0.5, 0.3])
    new = generalizer.generalize(query, name="new")
    assert new.name == "new"
    # The generalized path passes near the via point of a demonstration made for the query.
    path = aldmp.evaluate_path(new, samples=401).position
    t, truth = reach(query)
    assert np.linalg.norm(path - truth[200], axis=1).min() < 0.02
    with pytest.raises(aldmp.Error):
        generalizer.generalize([2.0, 2.0])
    with pytest.raises(aldmp.Error, match="query: expected 2 values"):
        generalizer.generalize([0.5])
    fixed = aldmp.Generalizer(library, width=1.0, speed_from=0, allow_extrapolation=True)
    # width is in mean nearest-neighbour distances; Generalizer.width in normalized units.
    assert aldmp.Generalizer(library, width=2.0).width == pytest.approx(2 * fixed.width, rel=1e-12)
    assert fixed.generalize([2.0, 2.0]).dofs == 2
    with pytest.raises(TypeError, match="unexpected keyword argument"):
        aldmp.Generalizer(library, kernel="gauss")


def test_library_files(library, tmp_path):
    paths = []
    for p, _ in library:
        paths.append(f"{p.name}.yaml")
        p.save(str(tmp_path / paths[-1]))
    aldmp.save_library(str(tmp_path / "library.yaml"), paths, [q for _, q in library])
    entries = aldmp.load_library(str(tmp_path / "library.yaml"))
    assert len(entries) == 6
    for entry, (p, q) in zip(entries, library):
        assert entry.primitive == p
        np.testing.assert_array_equal(entry.query, q)
        assert entry.source.endswith(f"{p.name}.yaml")
    assert aldmp.Generalizer(entries).generalize([0.4, 0.3]) == \
        aldmp.Generalizer(library).generalize([0.4, 0.3])
    with pytest.raises(aldmp.Error, match="nowhere.yaml"):
        aldmp.load_library(str(tmp_path / "nowhere.yaml"))


def test_generalizer_entries_and_errors(library):
    generalizer = aldmp.Generalizer(library)
    assert [e.primitive for e in generalizer.entries] == [p for p, _ in library]
    t, Y = reach([0.5, 0.3])
    other = aldmp.fit(t, Y, basis=10)
    with pytest.raises(aldmp.Error):
        aldmp.Generalizer(library + [(other, np.array([0.6, 0.3]))])
    with pytest.raises(aldmp.Error):
        aldmp.Generalizer(library[:1])
    with pytest.raises(aldmp.Error, match="query"):  # a non-finite query
        aldmp.Generalizer([(library[0][0], [np.nan, 1.0])] + library[1:])
