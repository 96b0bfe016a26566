"""In-memory stages for texture tests: a unit quad facing +Z seen by an orthographic
camera that it exactly fills, shaded by a UsdPreviewSurface whose emissiveColor (or
diffuseColor) is a UsdUVTexture."""

import numpy as np
import OpenImageIO as oiio
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade


def write_png(path, rgb8: np.ndarray):
    h, w, c = rgb8.shape
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(w, h, c, "uint8"))
    out.write_image(np.ascontiguousarray(rgb8, np.uint8))
    out.close()
    return str(path)


def quad_stage(texture_file, *, uv_max=1.0, wrap=("repeat", "repeat"), transform=None,
               slot="emissiveColor", extra=None, st_indexed=False):
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    mesh = UsdGeom.Mesh.Define(stage, "/World/quad")
    mesh.CreatePointsAttr([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    uv = [(0, 0), (uv_max, 0), (uv_max, uv_max), (0, uv_max)]
    pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray,
                                                 UsdGeom.Tokens.faceVarying)
    if st_indexed:
        pv.Set([uv[2], uv[0], uv[1], uv[3]])
        pv.SetIndices([1, 2, 0, 3])
    else:
        pv.Set(uv)
    cam = UsdGeom.Camera.Define(stage, "/World/main_cam")
    cam.CreateProjectionAttr(UsdGeom.Tokens.orthographic)
    cam.CreateHorizontalApertureAttr(20.0)   # tenths of a unit: 2 units wide
    cam.CreateVerticalApertureAttr(20.0)
    cam.CreateClippingRangeAttr(Gf.Vec2f(0.1, 100))
    UsdGeom.XformCommonAPI(cam).SetTranslate((0, 0, 5))
    mat = UsdShade.Material.Define(stage, "/World/Looks/tex")
    surf = UsdShade.Shader.Define(stage, "/World/Looks/tex/surf")
    surf.CreateIdAttr("UsdPreviewSurface")
    surf.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(1)
    surf.CreateInput("specularColor", Sdf.ValueTypeNames.Color3f).Set((0, 0, 0))
    surf.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set((0, 0, 0))
    for name, value in (extra or {}).items():
        surf.CreateInput(name, Sdf.ValueTypeNames.Float).Set(value)
    mat.CreateSurfaceOutput().ConnectToSource(surf.ConnectableAPI(), "surface")
    reader = UsdShade.Shader.Define(stage, "/World/Looks/tex/reader")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    tex = UsdShade.Shader.Define(stage, "/World/Looks/tex/image")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(str(texture_file))
    tex.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set(wrap[0])
    tex.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set(wrap[1])
    tex.CreateInput("fallback", Sdf.ValueTypeNames.Float4).Set((1, 0, 1, 1))
    st_source = reader
    if transform is not None:
        t2d = UsdShade.Shader.Define(stage, "/World/Looks/tex/t2d")
        t2d.CreateIdAttr("UsdTransform2d")
        t2d.CreateInput("in", Sdf.ValueTypeNames.Float2).ConnectToSource(
            reader.ConnectableAPI(), "result")
        t2d.CreateInput("translation", Sdf.ValueTypeNames.Float2).Set(transform)
        st_source = t2d
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(
        st_source.ConnectableAPI(), "result")
    out_name = "a" if slot == "opacity" else "rgb"
    tex.CreateOutput(out_name, Sdf.ValueTypeNames.Float3)
    kind = Sdf.ValueTypeNames.Float if slot == "opacity" else Sdf.ValueTypeNames.Color3f
    surf.CreateInput(slot, kind).ConnectToSource(tex.ConnectableAPI(), out_name)
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(mat)
    return stage
