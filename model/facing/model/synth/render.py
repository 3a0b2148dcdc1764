"""Headless rendering of a coloured body mesh with moderngl on EGL (Mesa's llvmpipe: no GPU, no display)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from facing.model.synth.camera import Camera

VERTEX_SHADER = """
#version 330
uniform mat4 mvp;
in vec3 in_position;
in vec3 in_colour;
out vec3 v_world;
out vec3 v_colour;
void main() {
    v_world = in_position;
    v_colour = in_colour;
    gl_Position = mvp * vec4(in_position, 1.0);
}
"""

# Flat shading from screen-space derivatives: no per-frame normals to compute on the CPU.
FRAGMENT_SHADER = """
#version 330
uniform vec3 eye;
uniform vec3 light_direction;
uniform vec3 light_colour;
uniform float ambient;
in vec3 v_world;
in vec3 v_colour;
out vec4 colour;
void main() {
    vec3 normal = normalize(cross(dFdx(v_world), dFdy(v_world)));
    if (dot(normal, eye - v_world) < 0.0) normal = -normal;
    float diffuse = max(dot(normal, light_direction), 0.0);
    colour = vec4(v_colour * (ambient + (1.0 - ambient) * diffuse * light_colour), 1.0);
}
"""


@dataclass(frozen=True)
class Prop:
    """A box in the scene: a bag, a chair's seat or back, a table that hides the legs."""

    centre: tuple[float, float, float]
    size: tuple[float, float, float]
    colour: tuple[float, float, float]
    yaw_deg: float = 0.0


CUBE_CORNERS = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)], dtype=np.float64)
CUBE_FACES = np.array(
    [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]],
    dtype=np.int32,
)


def prop_mesh(props: list[Prop]) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.int32]]:
    """Vertices, colours and triangles of boxes, in one mesh."""
    vertices, colours, faces = [], [], []
    for i, prop in enumerate(props):
        yaw = np.deg2rad(prop.yaw_deg)
        rotation = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
        vertices.append((CUBE_CORNERS * np.asarray(prop.size)) @ rotation.T + np.asarray(prop.centre))
        colours.append(np.tile(prop.colour, (8, 1)))
        faces.append(CUBE_FACES + 8 * i)
    return (
        np.concatenate(vertices).astype(np.float32),
        np.concatenate(colours).astype(np.float32),
        np.concatenate(faces).astype(np.int32),
    )


class Renderer:
    """One EGL context and framebuffer, reused for every body of a process."""

    def __init__(self, width: int, height: int, faces: NDArray[np.int32], vertex_count: int) -> None:
        import moderngl

        self.width, self.height = width, height
        self.ctx = moderngl.create_standalone_context(backend="egl")  # type: ignore[arg-type]  # moderngl's stub types it as a dict
        # Any: moderngl types program["name"] as any member kind, uniforms and attributes alike.
        self.program: Any = self.ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)
        self.positions = self.ctx.buffer(reserve=vertex_count * 12)
        self.colours = self.ctx.buffer(reserve=vertex_count * 12)
        self.indices = self.ctx.buffer(np.ascontiguousarray(faces, dtype=np.int32).tobytes())
        self.vao = self.ctx.vertex_array(
            self.program,
            [(self.positions, "3f", "in_position"), (self.colours, "3f", "in_colour")],
            index_buffer=self.indices,
            index_element_size=4,
        )
        self.fbo = self.ctx.framebuffer(
            color_attachments=[self.ctx.renderbuffer((width, height), 4)], depth_attachment=self.ctx.depth_renderbuffer((width, height))
        )

    def render(
        self,
        vertices: NDArray[np.float32],
        colours: NDArray[np.float32],
        camera: Camera,
        light_direction: NDArray[np.float64],
        light_colour: NDArray[np.float64],
        ambient: float,
        props: list[Prop] | None = None,
    ) -> NDArray[np.uint8]:
        """H × W × 4 RGBA, alpha 0 where there is no body; row 0 is the top of the image."""
        self.positions.write(np.ascontiguousarray(vertices, dtype=np.float32).tobytes())
        self.colours.write(np.ascontiguousarray(colours, dtype=np.float32).tobytes())
        mvp = camera.projection() @ camera.view()
        self.program["mvp"].write(mvp.T.astype(np.float32).tobytes())  # GLSL matrices are column-major
        self.program["eye"].value = tuple(float(v) for v in camera.eye)
        direction = light_direction / np.linalg.norm(light_direction)
        self.program["light_direction"].value = tuple(float(v) for v in direction)
        self.program["light_colour"].value = tuple(float(v) for v in light_colour)
        self.program["ambient"].value = float(ambient)
        self.fbo.use()
        self.ctx.enable(self.ctx.DEPTH_TEST)
        self.fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        self.vao.render()
        if props:
            vertices_p, colours_p, faces_p = prop_mesh(props)
            buffers = [self.ctx.buffer(vertices_p.tobytes()), self.ctx.buffer(colours_p.tobytes()), self.ctx.buffer(faces_p.tobytes())]
            vao = self.ctx.vertex_array(
                self.program,
                [(buffers[0], "3f", "in_position"), (buffers[1], "3f", "in_colour")],
                index_buffer=buffers[2],
                index_element_size=4,
            )
            vao.render()
            vao.release()
            for buffer in buffers:
                buffer.release()
        pixels = np.frombuffer(self.fbo.read(components=4), dtype=np.uint8).reshape(self.height, self.width, 4)
        return np.ascontiguousarray(pixels[::-1])  # OpenGL's first row is the bottom one
