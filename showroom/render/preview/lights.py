"""The preview's lights and camera: area lights as Lambertian spot lights matched to the
rectangle's irradiance (and drawn as emissive quads), directional lights, the sky-over-ground
ambient with the ground's one-bounce reflection, and the camera.  :class:`PreviewLights` is a
part of :class:`~showroom.render.preview.scene.Preview`."""

from __future__ import annotations

import math

import numpy as np

from ...errors import ShowroomError
from ...io.meshes import load_mesh
from .colour import illuminant_rgb, rectangle_irradiance
from .state import PreviewState
from .visibility import bake_visibility

# Lambertian emitter ↔ pyrender's own spot cone (gamma and raw modes): its fall-off
# min(1, cosθ / c)² carries the Lambertian flux π·I₀ when 2π(1 − 2c/3) = π, c = 3/4.
_SPOT_INNER_COS = 0.75
# pyrender's spot shadow camera has a field of view of 2·outer + π/16, which must stay below π.
_SPOT_OUTER_SHADOWS = math.radians(80.0)
_MAX_LIGHTS = 4  # pyrender.constants.MAX_N_LIGHTS, per kind


def _pose_towards(position, direction, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """Pose whose −Z axis points along ``direction`` (pyrender's lights shine along −Z), +Y as
    near ``up`` as it can (+Z, then +X, when ``up`` is parallel to the direction)."""
    f = np.asarray(direction, dtype=np.float64)
    f = f / np.linalg.norm(f)
    for candidate in (up, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)):
        right = np.cross(f, np.asarray(candidate, dtype=np.float64))
        if np.linalg.norm(right) > 1e-6:
            break
    right /= np.linalg.norm(right)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, np.cross(right, f), -f, position
    return m


class PreviewLights(PreviewState):
    """The lights-and-camera half of :class:`~showroom.render.preview.scene.Preview`."""

    def _add_lights(self) -> None:
        pr = self._pr
        counts = {"area": 0, "directional": 0}
        n_area = sum(1 for l in self.scene.lights if l.kind == "area")
        self._spots: list = []  # (position, axis, RGB intensity) for the ground's bounce
        outer = _SPOT_OUTER_SHADOWS if self.shadows else math.pi / 2
        inner = math.acos(_SPOT_INNER_COS)
        for light in self.scene.lights:
            if light.kind == "constant":
                continue
            counts[light.kind] += 1
            colour = illuminant_rgb(light.spectrum, self.observer, self._adapt)
            if light.kind == "directional":
                node = pr.DirectionalLight(color=colour, intensity=self._scale * light.intensity)
                self._pscene.add(node, name=light.name,
                                 pose=_pose_towards((0, 0, 0), light.direction, light.up))
                continue
            # Area light → spots over its rectangle (2 × 2 when it is the only one: a soft
            # terminator and a stepped penumbra), their irradiance at the target, on a surface
            # facing the light, matched to the rectangle's exactly.
            position, target, size = light.placement()
            d = float(np.linalg.norm(np.subtract(target, position)))
            e = rectangle_irradiance(light.intensity, size[0], size[1], d)
            k = 2 if n_area == 1 and self.colour == "exact" else 1
            m = light.to_world()
            offsets = [(0.0, 0.0)] if k == 1 else [(x, y) for x in (-0.5, 0.5)
                                                   for y in (-0.5, 0.5)]
            normal = np.asarray(light.normal)
            spots, geometry = [], 0.0
            for x, y in offsets:
                pos = (m @ np.array([x, y, 0.0, 1.0]))[:3]
                to = np.asarray(target) - pos
                dist = float(np.linalg.norm(to))
                geometry += float(np.dot(normal, to) / dist) * float(
                    np.dot(-to / dist, -normal)) / dist ** 2
                spots.append(pos)
            intensity = e / geometry
            for j, pos in enumerate(spots):
                spot = pr.SpotLight(color=colour, intensity=self._scale * intensity,
                                    innerConeAngle=inner, outerConeAngle=outer)
                self._pscene.add(spot, name=light.name if k == 1 else f"{light.name}#{j}",
                                 pose=_pose_towards(pos, light.normal, light.up))
                self._spots.append((pos, normal, self._scale * intensity * np.asarray(colour)))
            self._add_emitter_quad(light, colour)
        for kind, n in counts.items():
            if n > _MAX_LIGHTS:
                self.notes.append(f"{n} {kind} lights; pyrender shades with {_MAX_LIGHTS}")
        if counts["area"]:
            self.notes.append("area lights approximated by spot lights (hard or no shadows)")
        self._ground_light()

    def _bake_visibility(self) -> dict:
        """Each object's traced vertex visibility (:mod:`~showroom.render.preview.visibility`);
        the ground is not traced and blocks nothing (rays that reach it see its bounce).  The
        key is the area light where the scene has one; with several, their spots stay
        unshadowed."""
        found = self._find_ground()
        ground = found[0].name if found is not None else None
        area = [light for light in self.scene.lights if light.kind == "area"]
        if len(area) > 1:
            self.notes.append(f"{len(area)} area lights: their spots are not shadowed")
        objects = []
        for obj in self.scene.objects:
            if obj.name == ground:
                continue
            tm = load_mesh(obj.mesh)
            m = obj.matrix()
            v = np.asarray(tm.vertices, np.float64) @ m[:3, :3].T + m[:3, 3]
            n = np.asarray(tm.vertex_normals, np.float64) @ np.linalg.inv(m[:3, :3])
            objects.append((obj.name, v, n, np.asarray(tm.faces), True))
        try:
            out = bake_visibility(objects, area[0] if len(area) == 1 else None,
                                  ground_point=None if found is None else
                                  self._ground_point(found[1]))
        except (ShowroomError, ImportError, RuntimeError) as exc:  # no Mitsuba LLVM here
            self.notes.append(f"visibility not traced ({exc})")
            return {}
        self.notes.append("soft shadows and ambient occlusion traced per vertex")
        return out

    def _find_ground(self):
        """``(object, height)`` of the ground: the flat, upward-facing object at the bottom of
        the scene whose footprint covers every other object's; None when there is none.  Found
        once per preview (its geometry is fixed: :meth:`dress` changes materials only), the
        object as the current scene has it."""
        found = getattr(self, "_ground_found", False)
        if found is False:
            best = self._search_ground()
            found = self._ground_found = None if best is None else (best[0].name, best[1])
        return None if found is None else (self.scene.object(found[0]), found[1])

    def _search_ground(self):
        """:meth:`_find_ground`'s search of the scene's objects."""
        best, boxes = None, []
        for obj in self.scene.objects:
            tm = load_mesh(obj.mesh)
            v = np.asarray(tm.vertices) @ obj.matrix()[:3, :3].T + obj.matrix()[:3, 3]
            boxes.append((obj, v.min(axis=0), v.max(axis=0), tm, v))
        for obj, lo, hi, tm, v in boxes:
            span = max(hi[0] - lo[0], hi[2] - lo[2])
            if span <= 0 or hi[1] - lo[1] > 1e-6 * span:
                continue
            n = np.asarray(tm.vertex_normals) @ np.linalg.inv(obj.matrix()[:3, :3])
            if float(np.mean(n[:, 1] / np.maximum(np.linalg.norm(n, axis=1), 1e-12))) < 0.9:
                continue
            others = [(l2, h2) for o2, l2, h2, _, _ in boxes if o2 is not obj]
            if others and not all(l2[1] >= lo[1] - 1e-6 * span and l2[0] >= lo[0]
                                  and h2[0] <= hi[0] and l2[2] >= lo[2] and h2[2] <= hi[2]
                                  for l2, h2 in others):
                continue
            if best is None or span > best[2]:
                best = (obj, float(lo[1]), span)
        return None if best is None else best[:2]

    def _ground_light(self) -> None:
        """The ambient term from below (module docstring): the ground hides the constant light's
        lower half and reflects what falls on it, one bounce of interreflection, the ground
        taken as a Lambertian plane lit as at the point under the camera's target (its own
        shadow left out)."""
        if self.colour != "exact":
            return
        found = self._find_ground()
        if found is None:
            return
        obj, height = found
        state = self._materials[obj.material]
        albedo = state.albedo * state.texture_scale * self._texture_means.get(
            obj.material, np.ones(3))
        p = self._ground_point(height)
        up = np.array([0.0, 1.0, 0.0])
        e = np.array(self._ambient, dtype=np.float64)  # the ground sees the whole sky
        e_key = np.zeros(3)
        for pos, axis, rgb in self._spots:
            to = p - pos
            dist = float(np.linalg.norm(to))
            # pyrender's intensities carry π (pixels on the reflectance-factor scale): / π
            e_key += rgb / math.pi * max(float(np.dot(axis, to / dist)), 0.0) * max(
                float(np.dot(-to / dist, up)), 0.0) / dist ** 2
        e += e_key
        for light in self.scene.lights:
            if light.kind == "directional" and light.direction is not None:  # it has one
                e += (self.exposure * light.intensity
                      * illuminant_rgb(light.spectrum, self.observer, self._adapt)
                      * max(-float(np.dot(light.direction, up)), 0.0))
        ground = (albedo * e).astype(np.float32)  # π × the ground's radiance, as ambient_light
        # the area lights' part of it, which a traced vertex sees as lit as the ground it meets
        # (visibility.py's lit ground: the object's own shadow on the ground)
        key = (albedo * e_key).astype(np.float32)
        for st in self._materials.values():
            if st.pr_material.showroom_uniforms is not None:
                st.pr_material.showroom_uniforms.update(ground_light=ground, ground_key=key,
                                                        sky_up=up.astype(np.float32))
        self.notes.append(f"ambient light from below: the ground {obj.name!r}'s reflection "
                          "(one bounce), the constant light from above only")

    def _ground_point(self, height: float) -> np.ndarray:
        """The point of the ground (at ``height``) where its light is reckoned: under the
        camera's target."""
        p = np.array(self.scene.camera.target, dtype=np.float64)
        p[1] = height
        return p

    def _add_emitter_quad(self, light, colour) -> None:
        pr = self._pr
        m = light.to_world()
        corners = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [1, 1, 0, 1], [-1, 1, 0, 1]], float)
        pts = (corners @ m.T)[:, :3]
        # Wound counter-clockwise seen from the side the light faces; nudged 1 mm forward.
        pts += 1e-3 * np.asarray(light.normal)
        faces = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)
        if np.dot(np.cross(pts[1] - pts[0], pts[2] - pts[0]), light.normal) < 0:
            faces = faces[:, ::-1].copy()
        emission = self._scale * light.intensity * np.asarray(colour)
        if self.colour != "exact":
            emission = np.sqrt(np.maximum(emission, 0))  # pyrender squares the factor
        mat = pr.MetallicRoughnessMaterial(baseColorFactor=[0, 0, 0, 1], emissiveFactor=emission,
                                           metallicFactor=0.0, roughnessFactor=1.0)
        mat.showroom_coat_f0 = 0.0
        normals = np.tile(np.asarray(light.normal, dtype=np.float32), (4, 1))
        prim = pr.Primitive(positions=pts.astype(np.float32), normals=normals, indices=faces,
                            material=mat)
        self._pscene.add(pr.Mesh([prim], name=f"light:{light.name}"), name=f"light:{light.name}")

    def _add_camera(self) -> None:
        pr = self._pr
        cam = self.scene.camera
        aspect = self.width / self.height
        dist = float(np.linalg.norm(np.subtract(cam.target, cam.position)))
        camera = pr.PerspectiveCamera(yfov=math.radians(cam.fov_y(aspect)), aspectRatio=aspect,
                                      znear=max(1e-4, 0.01 * dist), zfar=None)
        self._camera_node = self._pscene.add(camera, name="camera", pose=cam.pose())
