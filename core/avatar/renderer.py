"""An OpenGL renderer for the avatar (moderngl; headless through EGL, e.g. Mesa's llvmpipe).

One :class:`AvatarRenderer` holds a context, an offscreen framebuffer (colour + depth) of the
camera's size, the mesh's static buffers (triangles, texture coordinates, inside weights) and
a texture of the appearance frame's size. A frame uploads the deformed vertex positions (and
their normals, for the optional lighting) and the frame's texture, draws, and reads back an
``(H, W, 3)`` uint8 RGB image (row 0 at the top). The camera and head pose are one 4x4 matrix
(:mod:`core.avatar.camera`): the GPU applies the pose, the CPU only deforms the mesh.

Several renderers may live in one thread: each call makes its own context current for its
duration (``with ctx``) and restores the previous one.

Overlays: ``wireframe`` draws the mesh edges, ``points`` marks vertices (the constrained
ones) as small squares. :meth:`AvatarRenderer.project` runs the same vertex transform through
transform feedback and returns where the GPU puts each vertex, in image pixels.
"""
from __future__ import annotations

import numpy as np

from core.avatar.camera import Camera, HeadPose, rotation_matrix

__all__ = ["AvatarRenderer", "RendererError", "create_context", "vertex_normals"]

_FIX = ("install it with  pip install 'moderngl>=5.8'  and the Mesa EGL driver with  "
        "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri")


class RendererError(RuntimeError):
    """OpenGL is unavailable or failed (message names the fix)."""


def create_context():
    """A standalone OpenGL >= 3.3 context: EGL first (headless), then the platform default."""
    try:
        import moderngl
    except ImportError:
        raise RendererError(f"the avatar renderer needs moderngl: {_FIX}") from None
    errors = []
    for kw in ({"backend": "egl"}, {}):
        try:
            return moderngl.create_standalone_context(require=330, **kw)
        except Exception as exc:              # no EGL / no display: try the next, then explain
            errors.append(f"{kw.get('backend', 'default')}: {exc}")
    raise RendererError("no OpenGL 3.3 context (" + "; ".join(errors) + f"); {_FIX}")


_VERT = """
#version 330
uniform mat4 mvp;
uniform mat3 rot;
uniform vec2 tex_scale;
in vec3 in_pos;
in vec3 in_normal;
in vec2 in_tex;
in float in_inside;
out vec2 v_tex;
out float v_inside;
out vec3 v_normal;
void main() {
    gl_Position = mvp * vec4(in_pos, 1.0);
    v_tex = (in_tex + 0.5) * tex_scale;
    v_inside = in_inside;
    v_normal = rot * in_normal;
}
"""
_FRAG = """
#version 330
uniform sampler2D tex;
uniform vec3 skin;
uniform float lighting;
uniform float textured;
in vec2 v_tex;
in float v_inside;
in vec3 v_normal;
out vec4 colour;
void main() {
    vec3 c = mix(skin, texture(tex, v_tex).rgb, v_inside * textured);
    if (lighting > 0.0) {
        vec3 n = normalize(v_normal);
        vec3 l = normalize(vec3(0.25, -0.35, 1.0));
        c *= (1.0 - lighting) + lighting * (0.25 + 0.75 * abs(dot(n, l)));
    }
    colour = vec4(c, 1.0);
}
"""
_LINE_VERT = """
#version 330
uniform mat4 mvp;
uniform float lift;
in vec3 in_pos;
void main() {
    vec4 p = mvp * vec4(in_pos, 1.0);
    p.z -= lift * p.w;
    gl_Position = p;
}
"""
_LINE_FRAG = """
#version 330
uniform vec3 colour;
out vec4 out_colour;
void main() { out_colour = vec4(colour, 1.0); }
"""
_FEEDBACK_VERT = """
#version 330
uniform mat4 mvp;
in vec3 in_pos;
out vec4 clip;
void main() { clip = mvp * vec4(in_pos, 1.0); }
"""


def vertex_normals(vertices: np.ndarray, triangles: np.ndarray, acc=None) -> np.ndarray:
    """(n, 3) float32 unit normals: the area-weighted sum of the triangles' normals."""
    v = np.asarray(vertices, np.float32)
    t = triangles
    fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    if acc is None:
        n = np.zeros_like(v)
        for k in range(3):
            np.add.at(n, t[:, k], fn)
    else:
        n = acc @ fn
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    return n.astype(np.float32, copy=False)


class AvatarRenderer:
    """Draws one mesh with a dynamic texture.

    Parameters
    ----------
    triangles : (n_tri, 3) int. texcoords : (n_vertices, 2) texel positions (x, y) in the
    texture's pixels. inside : (n_vertices,) texture weight in [0, 1] (0: skin tone).
    texture_size : (h, w). skin : (3,) RGB in [0, 1]. size : (H, W) of the images.
    """

    def __init__(self, triangles, texcoords, inside, texture_size, skin, size=(512, 512),
                 ctx=None):
        from scipy.sparse import csr_matrix

        self.ctx = ctx or create_context()
        ctx = self.ctx
        with ctx:
            self.size = (int(size[0]), int(size[1]))
            tri = np.ascontiguousarray(triangles, dtype=np.int32)
            self.triangles = tri
            n = int(len(texcoords))
            self.n_vertices = n
            rows, cols = tri.ravel(), np.repeat(np.arange(len(tri)), 3)
            self._acc = csr_matrix((np.ones(len(rows), np.float32), (rows, cols)),
                                   shape=(n, len(tri)))
            self._prog = ctx.program(vertex_shader=_VERT, fragment_shader=_FRAG)
            self._line = ctx.program(vertex_shader=_LINE_VERT, fragment_shader=_LINE_FRAG)
            self._fb_prog = ctx.program(vertex_shader=_FEEDBACK_VERT, varyings=["clip"])
            self._pos = ctx.buffer(reserve=n * 12, dynamic=True)
            self._nrm = ctx.buffer(np.zeros((n, 3), np.float32).tobytes(), dynamic=True)
            self._tex = ctx.buffer(np.ascontiguousarray(texcoords, np.float32).tobytes())
            self._ins = ctx.buffer(np.ascontiguousarray(inside, np.float32).tobytes())
            self._ibo = ctx.buffer(tri.tobytes())
            self._vao = ctx.vertex_array(self._prog, [(self._pos, "3f", "in_pos"),
                                                      (self._nrm, "3f", "in_normal"),
                                                      (self._tex, "2f", "in_tex"),
                                                      (self._ins, "1f", "in_inside")], self._ibo)
            e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
            self._edges = ctx.buffer(np.unique(e, axis=0).astype(np.int32).tobytes())
            self._wire = ctx.vertex_array(self._line, [(self._pos, "3f", "in_pos")], self._edges)
            self._points_ibo = ctx.buffer(reserve=4 * max(n, 1), dynamic=True)
            self._points = ctx.vertex_array(self._line, [(self._pos, "3f", "in_pos")],
                                            self._points_ibo)
            self._fb_vao = ctx.vertex_array(self._fb_prog, [(self._pos, "3f", "in_pos")])
            self._fb_out = ctx.buffer(reserve=n * 16)
            h, w = int(texture_size[0]), int(texture_size[1])
            self.texture_size = (h, w)
            self._texture = ctx.texture((w, h), 3, dtype="f4")
            self._texture.repeat_x = self._texture.repeat_y = False
            self._prog["tex_scale"].value = (1.0 / w, 1.0 / h)
            self._prog["skin"].value = tuple(float(c) for c in np.asarray(skin, float)[:3])
            self._color = ctx.renderbuffer((self.size[1], self.size[0]), 4)
            self._depth = ctx.depth_renderbuffer((self.size[1], self.size[0]))
            self.fbo = ctx.framebuffer([self._color], self._depth)
            self._n_points = 0
            #: the OpenGL renderer's name, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
            self.name = str(ctx.info.get("GL_RENDERER", ""))

    def release(self) -> None:
        """Free the GL objects."""
        with self.ctx:
            self._release()

    def _release(self) -> None:
        for obj in (self._vao, self._wire, self._points, self._fb_vao, self._pos, self._nrm,
                    self._tex, self._ins, self._ibo, self._edges, self._points_ibo, self._fb_out,
                    self._texture, self._color, self._depth, self.fbo, self._prog, self._line,
                    self._fb_prog):
            obj.release()

    def set_vertices(self, vertices: np.ndarray, *, normals: bool = True) -> None:
        """Upload a deformed mesh (n_vertices, 3) world px."""
        v = np.ascontiguousarray(vertices, np.float32)
        if v.shape != (self.n_vertices, 3):
            raise ValueError(f"expected ({self.n_vertices}, 3) vertices, got {v.shape}")
        with self.ctx:
            self._pos.write(v.tobytes())
            if normals:
                self._nrm.write(vertex_normals(v, self.triangles, self._acc).tobytes())

    def set_texture(self, image: np.ndarray) -> None:
        """Upload the frame's texture, (h, w, 3) float32 RGB in [0, 1]."""
        img = np.ascontiguousarray(image, np.float32)
        if img.shape != self.texture_size + (3,):
            raise ValueError(f"expected a {self.texture_size + (3,)} texture, got {img.shape}")
        with self.ctx:
            self._texture.write(img.tobytes())

    def draw(self, camera: Camera, pose: HeadPose | None = None, *, textured: bool = True,
             wireframe: bool = False, points=None, lighting: float = 0.0,
             background=(0.0, 0.0, 0.0), point_size: float = 5.0, read: bool = True):
        """Draw the uploaded mesh; returns (H, W, 3) uint8 RGB (or None when ``read`` is False).

        ``points``: vertex indices to mark; ``lighting`` in [0, 1] (0: texture as it is)."""
        with self.ctx:
            return self._draw(camera, pose, textured, wireframe, points, lighting, background,
                              point_size, read)

    def _draw(self, camera, pose, textured, wireframe, points, lighting, background,
              point_size, read):
        import moderngl

        if (camera.height, camera.width) != self.size:
            raise ValueError(f"camera is {camera.width}x{camera.height}, the renderer "
                             f"{self.size[1]}x{self.size[0]}")
        ctx = self.ctx
        mvp = np.asarray(camera.matrix(pose), np.float32)
        R = rotation_matrix(*(pose.as_array()[:3] if pose else (0, 0, 0)))
        self.fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE)
        self.fbo.clear(*[float(c) for c in background], 1.0, depth=1.0)
        self._prog["mvp"].write(mvp.T.tobytes())
        self._prog["rot"].write(np.asarray(R, np.float32).T.tobytes())
        self._prog["lighting"].value = float(lighting)
        self._prog["textured"].value = 1.0 if textured else 0.0
        self._texture.use(0)
        self._prog["tex"].value = 0
        self._vao.render(moderngl.TRIANGLES)
        if wireframe or points is not None and len(points):
            self._line["mvp"].write(mvp.T.tobytes())
        if wireframe:
            self._line["colour"].value = (0.1, 0.9, 0.3)
            self._line["lift"].value = 1e-4
            self._wire.render(moderngl.LINES)
        if points is not None and len(points):
            idx = np.ascontiguousarray(points, np.int32)
            self._points_ibo.orphan(4 * len(idx))
            self._points_ibo.write(idx.tobytes())
            ctx.point_size = float(point_size)
            self._line["colour"].value = (1.0, 0.15, 0.1)
            self._line["lift"].value = 2e-3
            self._points.render(moderngl.POINTS, vertices=len(idx))
        if not read:
            return None
        return self.read()

    def read(self) -> np.ndarray:
        """The framebuffer as (H, W, 3) uint8 RGB, row 0 at the top."""
        H, W = self.size
        with self.ctx:
            data = self.fbo.read(components=3, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(H, W, 3)[::-1]

    def project(self, camera: Camera, pose: HeadPose | None = None) -> np.ndarray:
        """Image pixels (n_vertices, 2) where the GPU puts the uploaded vertices (transform
        feedback of the same matrix the drawing uses)."""
        with self.ctx:
            self._fb_prog["mvp"].write(np.asarray(camera.matrix(pose), np.float32).T.tobytes())
            self._fb_vao.transform(self._fb_out, vertices=self.n_vertices)
            raw = self._fb_out.read()
        clip = np.frombuffer(raw, np.float32).reshape(-1, 4).astype(np.float64)
        ndc = clip[:, :2] / clip[:, 3:4]
        return np.c_[(ndc[:, 0] + 1) * camera.width / 2 - 0.5,
                     (1 - ndc[:, 1]) * camera.height / 2 - 0.5]
