"""The Mitsuba integrator ``path_footprint``: ``path`` that keeps camera-ray differentials.

Mitsuba 3.9.1's shipped integrators (``path``, ``direct``, ``prb``, ...) intersect with a
plain ``Ray3f``: ``si.duv_dx`` and ``si.duv_dy`` reach a texture's ``eval`` as literal
zeros (checked in ``tests/test_filtering.py``), so a texture cannot know its pixel
footprint. This integrator is a unidirectional path tracer with next-event estimation,
multiple importance sampling and Russian roulette, like ``path``; at the camera vertex it
calls ``si.compute_uv_partials(ray)`` with the sensor's ray differential (one pixel step,
scaled by Mitsuba by ``1/sqrt(spp)``), so textures see the footprint of primary hits.
Deeper vertices keep zero partials: they are evaluated unfiltered, as with ``path``.
Cost: one ``compute_uv_partials`` per camera ray (a few dozen flops), nothing per bounce.

With ``emitters = all``, next-event estimation samples every emitter at every vertex
(one direction and one shadow ray each) instead of one emitter chosen at random: the
choice of emitter is then no longer a source of noise (on ``scenes/plane.xml``, sun and
sky, the 1-spp error of a constant-reflectance plane falls from 0.144 to 0.051, 24 % to
8 % of its mean), at the cost of one more shadow ray and BSDF evaluation per extra
emitter. All BSDF work of a vertex (every emitter's ``eval_pdf`` and the
``eval_pdf_sample``) is one virtual call (``dr.dispatch``): inside it the interaction is
one set of variables, so a texture's per-interaction cache evaluates a Python texture once
per vertex, not once per emitter (separate calls hand it fresh copies). 16-spp render
time over ``one``, two runs: 1.46-1.55x before, 0.99-1.02x now on that scene; 1.18-1.31x
before, 1.09-1.15x now on ``scenes/solid.xml`` from afar (several BSDFs, more shadow
rays); same image to 4e-7.

.. pluginparameters::

 * - max_depth
   - |int|
   - Longest path depth (-1: infinite), as ``path``. Default: -1.
 * - rr_depth
   - |int|
   - Depth at which Russian roulette starts, as ``path``. Default: 5.
 * - hide_emitters
   - |bool|
   - Hide directly visible emitters. Default: false.
 * - emitters
   - |string|
   - Next-event estimation per vertex: ``one`` (an emitter chosen at random, as
     ``path``) or ``all`` (every emitter, see above). Default: ``one``.
"""

from __future__ import annotations

from typing import Any

import drjit as dr

INTEGRATOR = "path_footprint"
#: Values of the ``emitters`` parameter.
EMITTER_MODES = ("one", "all")


def mis_weight(pdf_a: Any, pdf_b: Any) -> Any:
    """Power heuristic; 0 where both pdfs vanish."""
    a2 = pdf_a * pdf_a
    w = a2 / (a2 + pdf_b * pdf_b)
    return dr.detach(dr.select(dr.isfinite(w), w, 0.0))


def _make_class():
    import mitsuba as mi

    class PathFootprintIntegrator(mi.SamplingIntegrator):
        __doc__ = __doc__

        def __init__(self, props: mi.Properties) -> None:
            mi.SamplingIntegrator.__init__(self, props)
            max_depth = props.get("max_depth", -1)
            if not isinstance(max_depth, int) or max_depth < -1:
                raise ValueError(f"{INTEGRATOR}: parameter 'max_depth' must be an integer "
                                 f">= -1, got {max_depth!r}.")
            self.max_depth = 0xFFFFFFFF if max_depth == -1 else max_depth
            self.rr_depth = props.get("rr_depth", 5)
            if not isinstance(self.rr_depth, int) or self.rr_depth < 1:
                raise ValueError(f"{INTEGRATOR}: parameter 'rr_depth' must be a positive "
                                 f"integer, got {self.rr_depth!r}.")
            self.hide_emitters = bool(props.get("hide_emitters", False))
            self.emitters = props.get("emitters", "one")
            if self.emitters not in EMITTER_MODES:
                raise ValueError(f"{INTEGRATOR}: parameter 'emitters' must be one of "
                                 f"{', '.join(EMITTER_MODES)}, got {self.emitters!r}.")

        def _emitter_samples(self, scene, sampler, si, active):
            """``emitters = all``: one direction sample per emitter, the first emitter's
            last (the sampler's order of the former per-emitter loop), each with its
            weight, visibility included."""
            emitters = scene.emitters()
            out = []
            for em in (*emitters[1:], emitters[0]):
                ds, w = em.sample_direction(si, sampler.next_2d(), active)
                ok = active & (ds.pdf != 0.0)
                ok &= ~scene.ray_test(si.spawn_ray_to(ds.p), ok)
                out.append((ds, dr.select(ok, w, 0.0), ok))
            return out

        def _direct(self, scene, sampler, si, bsdf, ctx, beta, active, active_next):
            """Next-event estimation at ``si`` and the BSDF sample: the radiance of the
            emitters other than the one whose direction goes into MIS with the BSDF
            sample (``emitters = all``; 0 with ``one``), that direction sample with its
            weight (visibility included), and ``eval_pdf_sample``'s four results."""
            import mitsuba as mi

            emitters = scene.emitters()
            if self.emitters == "one" or not emitters:
                ds, w = scene.sample_emitter_direction(si, sampler.next_2d(), True, active)
                # Evaluation and sampling in one call, as Mitsuba's path does: a texture
                # then sees one interaction (its per-interaction cache evaluates it
                # once; from Python, two calls hand it two copies, evaluated twice).
                res = bsdf.eval_pdf_sample(ctx, si, si.to_local(ds.d), sampler.next_1d(),
                                           sampler.next_2d(), active_next)
                return (mi.Spectrum(0.0), ds, w, *res)
            samples = self._emitter_samples(scene, sampler, si, active)
            s1, s2 = sampler.next_1d(), sampler.next_2d()
            wos = [si.to_local(ds.d) for ds, _, _ in samples]
            oks = [ok for _, _, ok in samples]

            def every_emitter(b, ctx, si, wos, oks, s1, s2, active):
                # One virtual call for all BSDF work at this vertex: inside it the
                # interaction is one set of variables, so a texture evaluated by the
                # first eval_pdf is found in its per-interaction cache by the others
                # (separate calls hand it fresh copies: it was evaluated once per
                # emitter).
                evals = [b.eval_pdf(ctx, si, wo, ok) for wo, ok in zip(wos[:-1], oks[:-1])]
                return evals, b.eval_pdf_sample(ctx, si, wos[-1], s1, s2, active)

            evals, res = dr.dispatch(bsdf, every_emitter, ctx, si, wos, oks, s1, s2,
                                     active | active_next)
            L = mi.Spectrum(0.0)
            for (ds, w, ok), (val, pdf) in zip(samples[:-1], evals):
                mis = dr.select(ds.delta, 1.0, mis_weight(ds.pdf, pdf))
                L = L + dr.select(ok, beta * mis * val * w, 0.0)
            ds, w, _ = samples[-1]
            return (L, ds, w, *res)

        def _emitter_pdf(self, scene, ref, ds, active):
            # The density of the direction under next-event estimation. With every
            # emitter sampled there is no selection probability: the emitter's own
            # density (the scene's divides by the selection probability, which is not
            # uniform when an emitter has a sampling_weight).
            if self.emitters == "all" and scene.emitters():
                return ds.emitter.pdf_direction(ref, ds, active)
            return scene.pdf_emitter_direction(ref, ds, active)

        @dr.syntax
        def sample(self, scene, sampler, ray, medium=None, active=True):
            import mitsuba as mi  # dr.syntax recompiles the body: closures are not seen

            ctx = mi.BSDFContext()
            # The camera vertex, with its pixel footprint, is intersected before the
            # loop: a symbolic loop's copy of the ray differential keeps neither its flag
            # nor its offsets. Later vertices have zero partials (unfiltered).
            si = scene.ray_intersect(mi.Ray3f(ray), ray_flags=mi.RayFlags.All, coherent=True,
                                     active=active)
            si.compute_uv_partials(ray)
            ray = mi.Ray3f(ray)
            depth = mi.UInt32(0)
            L = mi.Spectrum(0.0)
            beta = mi.Spectrum(1.0)
            eta = mi.Float(1.0)
            active = mi.Bool(active)
            prev_si = dr.zeros(mi.SurfaceInteraction3f)
            prev_pdf = mi.Float(1.0)
            prev_delta = mi.Bool(True)
            max_depth = mi.UInt32(self.max_depth)
            while dr.hint(active, max_iterations=-1, label="path_footprint"):
                camera = depth == 0
                # Emitter hit by the BSDF sample (or seen directly), MIS-weighted.
                ds = mi.DirectionSample3f(scene, si=si, ref=prev_si)
                em_pdf = self._emitter_pdf(scene, prev_si, ds, ~prev_delta)
                seen = ~(camera & self.hide_emitters)
                Le = beta * mis_weight(prev_pdf, em_pdf) * ds.emitter.eval(si, active & seen)
                L = L + Le

                active_next = (depth + 1 < max_depth) & si.is_valid() & active
                bsdf = si.bsdf(ray)

                # Next-event estimation.
                active_em = active_next & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
                L_others, ds, em_weight, bsdf_val, bsdf_pdf, bs, bsdf_weight = self._direct(
                    scene, sampler, si, bsdf, ctx, beta, active_em, active_next)
                L = L + L_others
                active_em &= ds.pdf != 0.0
                mis_em = dr.select(ds.delta, 1.0, mis_weight(ds.pdf, bsdf_pdf))
                L = L + dr.select(active_em, beta * mis_em * bsdf_val * em_weight, 0.0)

                # The BSDF sample gives the next vertex.
                ray = si.spawn_ray(si.to_world(bs.wo))
                eta *= bs.eta
                beta *= bsdf_weight
                prev_si = dr.detach(si, True)
                prev_pdf = bs.pdf
                prev_delta = mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta)

                # Russian roulette.
                beta_max = dr.max(mi.unpolarized_spectrum(beta))
                active_next &= beta_max != 0.0
                rr_prob = dr.minimum(beta_max * eta * eta, 0.95)
                rr_active = depth >= self.rr_depth
                beta[rr_active] *= dr.rcp(rr_prob)
                rr_continue = sampler.next_1d() < rr_prob
                active_next &= ~rr_active | rr_continue

                depth[si.is_valid()] += 1
                active = active_next
                si = scene.ray_intersect(ray, ray_flags=mi.RayFlags.All, coherent=False,
                                         active=active)
            return L, depth != 0, []

        def aov_names(self) -> list[str]:
            return []

        def to_string(self) -> str:
            depth = -1 if self.max_depth == 0xFFFFFFFF else self.max_depth
            return (f"PathFootprintIntegrator[max_depth = {depth}, rr_depth = {self.rr_depth}, "
                    f"hide_emitters = {self.hide_emitters}, emitters = {self.emitters}]")

    return PathFootprintIntegrator


def register_current() -> None:
    """Register ``path_footprint`` for the active variant (JIT or scalar)."""
    import mitsuba as mi

    if mi.variant() is None:
        return
    cls = _make_class()
    mi.register_integrator(INTEGRATOR, lambda props: cls(props))
