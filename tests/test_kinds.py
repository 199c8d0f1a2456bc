"""The noise-kind interface: a kind defined in this file alone (parameters and layer)
round-trips through the descriptor's JSON (format 4), is validated, and is evaluated by
the texture in all three ways, with seeds of its own; unknown kinds are refused."""

from __future__ import annotations

import json
from dataclasses import dataclass, replace

import drjit as dr
import numpy as np
import pytest

from mi_gabor import kinds
from mi_gabor.descriptor import Descriptor, GaborNoise, float32_json
from mi_gabor.descriptor_limits import check_range
from mi_gabor.errors import MiGaborError
from mi_gabor.kinds.base import Layer, LayerParams
from mi_gabor.texture import ProceduralTexture, synthesize

from .helpers import gray_descriptor

m = dr.llvm.ad


class _StepLayer(Layer):
    """Adds ``level`` on cells of side ``cell`` whose hash with the layer's seed is odd,
    0 elsewhere: a kind whose value depends on its seed. Filtered, its mean; its
    gradient is 0."""

    kind = "test_step"

    def __init__(self, params, seed, options):
        super().__init__(options)
        self.params = params
        self.seed = seed

    def _value(self, X):
        from mi_gabor.noise import hash_u32

        Float = type(X[0])
        UInt32 = dr.uint32_array_t(Float)
        Int32 = dr.int32_array_t(Float)
        cx = UInt32(Int32(dr.floor(X[0] / self.params.cell)))
        cy = UInt32(Int32(dr.floor(X[1] / self.params.cell)))
        h = hash_u32(hash_u32(cx ^ UInt32(self.seed)) ^ cy)
        return dr.select((h & 1) == 1, Float(self.params.level), Float(0.0))

    def point(self, X, active, total):
        return total + self._value(X)

    def gradient(self, X, active, total, grad):
        return total + self._value(X), grad

    def filtered(self, X, footprint, active, total, removed_var, evaluated):
        lv = self.params.level
        return total + 0.5 * lv, removed_var + 0.25 * lv * lv, evaluated + 1.0

    def noises_per_lookup(self):
        return 1


@dataclass(frozen=True)
class _Step(LayerParams):
    KIND = "test_step"
    level: float
    cell: float

    def to_json(self):
        return {"level": float32_json(self.level, "level"),
                "cell": float32_json(self.cell, "cell")}

    @classmethod
    def from_json(cls, reader, data, where):
        d = reader.obj(data, where, {"level", "cell"})
        return cls(float(reader.number(d["level"], f"{where}.level")),
                   float(reader.number(d["cell"], f"{where}.cell", 0.0, True)))

    def check_limits(self, source, where):
        check_range(source, f"{where}.level", self.level, -10.0, 10.0)

    def nbytes(self):
        return 8

    def layer(self, seed, m, options):
        return _StepLayer(self, seed(0), options)


@pytest.fixture
def step_kind(monkeypatch):
    monkeypatch.setitem(kinds.LAYER_KINDS, _Step.KIND, _Step)
    return _Step


def _with_step(level=0.5, cell=3.0) -> Descriptor:
    d = gray_descriptor([GaborNoise(0.3, 0.05, 0.2, (1.0, 2.0), 0.4, 0.1, 4)])
    ch = replace(d.channels[0], layers=(_Step(level, cell),))
    return d.replace(channels=(ch,))


def test_a_layer_round_trips_as_format_4(step_kind):
    d = _with_step()
    data = d.to_dict()
    assert data["version"] == 4
    assert data["channels"][0]["layers"] == [{"kind": "test_step", "level": 0.5, "cell": 3.0}]
    back = Descriptor.from_json(d.to_json())
    assert back.channels[0].layers == (_Step(0.5, 3.0),)
    assert back.to_json() == d.to_json()
    assert d.n_layers() == {"test_step": 1}
    assert d.nbytes()["layers"] == 8
    from mi_gabor.app.cli import describe

    text = describe(back, "x.json")
    assert "test_step 1" in text and "\n    test_step\n" in text and "layers 8)" in text
    # Without layers the oldest version that holds it is written, as before.
    assert gray_descriptor([]).to_dict()["version"] == 2


def test_unknown_kinds_and_bad_fields_are_one_sentence(step_kind):
    data = _with_step().to_dict()
    data["channels"][0]["layers"][0]["kind"] = "mystery"
    with pytest.raises(MiGaborError, match=r"channels\[0\]\.layers\[0\]\.kind' is 'mystery', "
                                           r"not a kind of noise .* \(known: .*test_step"):
        Descriptor.from_json(json.dumps(data), "x.json")
    data = _with_step(level=50.0).to_dict()
    with pytest.raises(MiGaborError, match=r"x.json: field 'channels\[0\]\.layers\[0\]\.level' "
                                           r"must be in \[-10, 10\], got 50.0"):
        Descriptor.from_json(json.dumps(data), "x.json")
    data = _with_step().to_dict()
    data["channels"][0]["layers"][0]["size"] = 1
    with pytest.raises(MiGaborError, match=r"layers\[0\]\.size' is not a known field"):
        Descriptor.from_json(json.dumps(data), "x.json")
    # A version 3 file has no layers.
    data = _with_step().to_dict()
    data["version"] = 3
    with pytest.raises(MiGaborError, match=r"channels\[0\]\.layers' is not a known field"):
        Descriptor.from_json(json.dumps(data), "x.json")


def test_too_many_layers_are_refused(step_kind):
    from mi_gabor.descriptor_limits import MAX_LAYERS

    d = _with_step()
    ch = replace(d.channels[0], layers=(_Step(0.1, 2.0),) * (MAX_LAYERS + 1))
    with pytest.raises(MiGaborError, match=f"at most {MAX_LAYERS} are allowed"):
        Descriptor.from_json(d.replace(channels=(ch,)).to_json(), "x.json")


def test_the_texture_sums_a_layer_in_every_evaluation(step_kind):
    base = gray_descriptor(_with_step().channels[0].noises)
    d = _with_step(level=0.5, cell=3.0)
    a = synthesize(base, 48, 48, stage="noise")[..., 0]
    b = synthesize(d, 48, 48, stage="noise")[..., 0]
    step = b - a
    # Exactly the layer's values: 0 or 0.5 (float32 sums), constant on 3 x 3 cells.
    assert set(np.round(np.unique(step), 5).tolist()) == {0.0, 0.5}
    cells = step[:45, :45].reshape(15, 3, 15, 3)
    assert np.allclose(cells, cells[:, :1, :, :1])
    assert 0.3 < (step > 0.25).mean() < 0.7
    tex = ProceduralTexture(d)
    X = [m.Float(np.linspace(0.5, 40.0, 97).tolist()), m.Float(np.linspace(3.0, 9.0, 97).tolist())]
    # Filtered: its mean and variance go where the footprint's do.
    fp = [[m.Float(2.0), m.Float(0.0)], [m.Float(0.0), m.Float(2.0)]]
    sums, removed, evaluated = tex.filtered_noise_sum(X, fp)
    plain_sums, plain_removed, plain_eval = ProceduralTexture(base).filtered_noise_sum(X, fp)
    np.testing.assert_allclose(np.asarray(sums[0]) - np.asarray(plain_sums[0]), 0.25, atol=1e-6)
    np.testing.assert_allclose(np.asarray(removed[0]) ** 2 - np.asarray(plain_removed[0]) ** 2,
                               0.0625, atol=1e-5)
    np.testing.assert_array_equal(np.asarray(evaluated), np.asarray(plain_eval) + 1.0)
    # The gradient path sums it too; the unfiltered count includes it.
    _, grads = tex.noise_sum(X, gradient=True)
    _, base_grads = ProceduralTexture(base).noise_sum(X, gradient=True)
    np.testing.assert_array_equal(np.asarray(grads[0][0]), np.asarray(base_grads[0][0]))
    assert float(tex.filtered_noise_sum(X)[2][0]) == 2.0


def test_a_layer_draws_seeds_of_its_own(step_kind):
    d = _with_step()
    tex = ProceduralTexture(d, seed=7)
    gabor, step = tex.layers()[0]
    assert isinstance(step, _StepLayer)
    gabor_seeds = set(np.asarray(gabor.seed).tolist())
    assert step.seed not in gabor_seeds
    assert step.seed == tex._noise_seed(0, kinds.SEED_SLOTS["layers"])
    # Another texture seed, another realisation of the layer; the same, the same.
    assert ProceduralTexture(d, seed=8).layers()[0][1].seed != step.seed
    assert ProceduralTexture(d, seed=7).layers()[0][1].seed == step.seed


def test_each_layers_parameters_get_names_of_their_own(step_kind, monkeypatch):
    def params(self):
        return {"level": self.seed}

    monkeypatch.setattr(_StepLayer, "parameters", params)
    d = _with_step()
    ch = replace(d.channels[0], layers=(_Step(0.1, 2.0), _Step(0.2, 2.0)))
    names = ProceduralTexture(d.replace(channels=(ch,))).parameters()[0]
    assert sorted(names) == ["frequency", "test_step0.level", "test_step1.level", "weight"]
    assert names["test_step0.level"] != names["test_step1.level"]
    assert sorted(ProceduralTexture(d).parameters()[0]) == ["frequency", "test_step.level",
                                                            "weight"]
