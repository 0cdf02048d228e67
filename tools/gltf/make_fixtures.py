#!/usr/bin/env python3
"""Writes the glTF test models in tests/references/gltf/ with pygltflib, a writer other than
Cloudscape's own generator (src/gltf_gen.rs), each exercising one material feature:

  vertex_colors.gltf     COLOR_0 (RGBA float) multiplying a white base color: red left, green right
  texture_transform.gltf a 2x2 black/white checker moved by KHR_texture_transform
                         (offset 0.5, 0): where the plain texture is black the model is white
  texture_rotation.gltf  the same texture rotated a quarter turn (rotation pi/2: u' = v), so the
                         halves lie top (black) and bottom (white)
  emissive.gltf          emissiveFactor (1, 0.5, 0.25) with KHR_materials_emissive_strength 4
  alpha_mask.gltf        alphaMode MASK, cutoff 0.5: the base color texture's left half has
                         alpha 0.2 (cut away), its right half alpha 1
  double_sided.gltf      two quads facing away from +z: the left one doubleSided, the right not
  uv1.gltf               the base color texture read through TEXCOORD_1 (TEXCOORD_0 points
                         at the texture's black half)
  unsupported.gltf       a normalTexture and KHR_materials_clearcoat: drawn without, warned once

Every model is a 2 x 2 m quad (or two) in the z = 0 plane, facing +z, centred at the origin.
    pip install pygltflib==1.16.*
    python3 tools/gltf/make_fixtures.py
"""
import base64
import io
import os
import struct
import zlib

import pygltflib as g

OUT = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "references", "gltf")
os.makedirs(OUT, exist_ok=True)


def png(width, height, pixels):
    """An RGBA8 PNG from rows of (r, g, b, a) tuples, as a data URI."""
    raw = b"".join(b"\x00" + bytes(c for px in row for c in px) for row in pixels)

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0))
    data += chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    return "data:image/png;base64," + base64.b64encode(data).decode()


def quad(x0=-1.0, x1=1.0, facing=1.0):
    """Positions, normals, uvs and indices of a quad in z = 0 (counter-clockwise seen from the
    side it faces)."""
    pos = [(x0, -1.0, 0.0), (x1, -1.0, 0.0), (x1, 1.0, 0.0), (x0, 1.0, 0.0)]
    nrm = [(0.0, 0.0, facing)] * 4
    uv = [(0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (0.0, 0.0)]
    idx = [0, 1, 2, 0, 2, 3] if facing > 0 else [0, 2, 1, 0, 3, 2]
    return pos, nrm, uv, idx


class Builder:
    def __init__(self):
        self.gltf = g.GLTF2(asset=g.Asset(generator="pygltflib (tools/gltf/make_fixtures.py)"))
        self.blob = bytearray()
        self.gltf.scenes = [g.Scene(nodes=[])]
        self.gltf.scene = 0

    def view(self, data, target):
        while len(self.blob) % 4:
            self.blob.append(0)
        self.gltf.bufferViews.append(g.BufferView(buffer=0, byteOffset=len(self.blob), byteLength=len(data), target=target))
        self.blob += data
        return len(self.gltf.bufferViews) - 1

    def accessor(self, values, kind, comps):
        fmt = "<" + ("I" if kind == "idx" else "f") * comps
        data = b"".join(struct.pack(fmt, *(v if comps > 1 else (v,))) for v in values)
        view = self.view(data, g.ELEMENT_ARRAY_BUFFER if kind == "idx" else g.ARRAY_BUFFER)
        types = {1: g.SCALAR, 2: g.VEC2, 3: g.VEC3, 4: g.VEC4}
        acc = g.Accessor(
            bufferView=view,
            componentType=g.UNSIGNED_INT if kind == "idx" else g.FLOAT,
            count=len(values),
            type=types[comps],
        )
        if kind == "pos":
            acc.min = [min(v[i] for v in values) for i in range(3)]
            acc.max = [max(v[i] for v in values) for i in range(3)]
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1

    def texture(self, uri):
        self.gltf.images.append(g.Image(uri=uri))
        if not self.gltf.samplers:
            self.gltf.samplers.append(g.Sampler(magFilter=g.NEAREST, minFilter=g.NEAREST))
        self.gltf.textures.append(g.Texture(source=len(self.gltf.images) - 1, sampler=0))
        return len(self.gltf.textures) - 1

    def material(self, m):
        self.gltf.materials.append(m)
        return len(self.gltf.materials) - 1

    def mesh(self, q, material, colors=None, uv1=None):
        pos, nrm, uv, idx = q
        attrs = g.Attributes(
            POSITION=self.accessor(pos, "pos", 3),
            NORMAL=self.accessor(nrm, "f", 3),
            TEXCOORD_0=self.accessor(uv, "f", 2),
        )
        if colors is not None:
            attrs.COLOR_0 = self.accessor(colors, "f", 4)
        if uv1 is not None:
            attrs.TEXCOORD_1 = self.accessor(uv1, "f", 2)
        prim = g.Primitive(attributes=attrs, indices=self.accessor(idx, "idx", 1), material=material)
        self.gltf.meshes.append(g.Mesh(primitives=[prim]))
        self.gltf.nodes.append(g.Node(mesh=len(self.gltf.meshes) - 1))
        self.gltf.scenes[0].nodes.append(len(self.gltf.nodes) - 1)

    def save(self, name, extensions=()):
        self.gltf.extensionsUsed = list(extensions)
        self.gltf.buffers = [g.Buffer(byteLength=len(self.blob), uri="data:application/octet-stream;base64," + base64.b64encode(bytes(self.blob)).decode())]
        self.gltf.save(os.path.join(OUT, name))


def pbr(color=(1.0, 1.0, 1.0, 1.0), texture=None, tex_coord=0, transform=None):
    info = None
    if texture is not None:
        info = g.TextureInfo(index=texture, texCoord=tex_coord)
        if transform is not None:
            info.extensions = {"KHR_texture_transform": transform}
    return g.PbrMetallicRoughness(baseColorFactor=list(color), baseColorTexture=info, metallicFactor=0.0, roughnessFactor=1.0)


# Left half black, right half white (uv x < 0.5 is black).
halves = png(2, 2, [[(0, 0, 0, 255), (255, 255, 255, 255)]] * 2)

b = Builder()
m = b.material(g.Material(pbrMetallicRoughness=pbr()))
red, green = (1.0, 0.0, 0.0, 1.0), (0.0, 1.0, 0.0, 1.0)
b.mesh(quad(), m, colors=[red, green, green, red])
b.save("vertex_colors.gltf")

b = Builder()
t = b.texture(halves)
m = b.material(g.Material(pbrMetallicRoughness=pbr(texture=t, transform={"offset": [0.5, 0.0]})))
b.mesh(quad(), m)
b.save("texture_transform.gltf", ["KHR_texture_transform"])

b = Builder()
t = b.texture(halves)
m = b.material(g.Material(pbrMetallicRoughness=pbr(texture=t, transform={"rotation": 1.5707963267948966})))
b.mesh(quad(), m)
b.save("texture_rotation.gltf", ["KHR_texture_transform"])

b = Builder()
m = b.material(
    g.Material(
        pbrMetallicRoughness=pbr(color=(0.1, 0.1, 0.1, 1.0)),
        emissiveFactor=[1.0, 0.5, 0.25],
        extensions={"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}},
    )
)
b.mesh(quad(), m)
b.save("emissive.gltf", ["KHR_materials_emissive_strength"])

b = Builder()
t = b.texture(png(2, 2, [[(255, 255, 255, 51), (255, 255, 255, 255)]] * 2))
m = b.material(g.Material(pbrMetallicRoughness=pbr(texture=t), alphaMode=g.MASK, alphaCutoff=0.5))
b.mesh(quad(), m)
b.save("alpha_mask.gltf")

b = Builder()
two = b.material(g.Material(pbrMetallicRoughness=pbr(), doubleSided=True))
one = b.material(g.Material(pbrMetallicRoughness=pbr(), doubleSided=False))
b.mesh(quad(-1.0, -0.05, facing=-1.0), two)
b.mesh(quad(0.05, 1.0, facing=-1.0), one)
b.save("double_sided.gltf")

b = Builder()
t = b.texture(halves)
m = b.material(g.Material(pbrMetallicRoughness=pbr(texture=t, tex_coord=1)))
q = quad()
b.mesh(q, m, uv1=[(0.75, 0.5)] * 4)
# TEXCOORD_0 (the quad's own uvs) covers both halves; TEXCOORD_1 reads the white half only.
b.save("uv1.gltf")

b = Builder()
t = b.texture(halves)
m = b.material(
    g.Material(
        pbrMetallicRoughness=pbr(color=(0.5, 0.5, 0.5, 1.0)),
        normalTexture=g.NormalMaterialTexture(index=t),
        extensions={"KHR_materials_clearcoat": {"clearcoatFactor": 1.0}},
    )
)
b.mesh(quad(), m)
b.mesh(quad(), m)
b.save("unsupported.gltf", ["KHR_materials_clearcoat"])
print("wrote", sorted(os.listdir(OUT)))
