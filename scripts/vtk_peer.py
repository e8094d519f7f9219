#!/usr/bin/python3
"""The VTK peer of `slitview bench` (docs/benchmarks.md, "VTK side by side").

    vtk_peer.py --check          exit 0 when VTK (python3-vtk9) and an X server
                                 for it (DISPLAY, or Xvfb to start) are there
    vtk_peer.py REQUEST.json     render the request's views with
                                 vtkGPUVolumeRayCastMapper and
                                 vtkFixedPointVolumeRayCastMapper; write
                                 result.json and one float32 .npy image per
                                 view and mapper (height x width x 4, RGBA in
                                 [0, 1], row 0 at the top) into out_dir

The request (written by slitview's BenchPeer.cpp) holds the volume as raw
float32 voxels (x fastest) with VTK's point spacing and origin (slitview's
voxel centres), the rigid user matrix of the vtkVolume, the transfer
function's keys in data values, the opacity unit distance and the sample
distance (world mm = VTK data units), the image size and per view the eye
and the screen corners in world mm.

Cameras (VTK 9.1): the off-axis projection applies the normal view
transform first and reads the eye and the screen corners in the
coordinates it produces, and the GPU mapper starts rays at the camera
position. So: Position at the eye, looking straight at the screen along -z
(up +y), the screen corners given relative to the eye, EyePosition
(0, 0, 0), EyeSeparation 0; MultiSamples 0 on the render window.

Debian's VTK renders through GLX only (no OSMesa or EGL window class), so
without a DISPLAY this script starts Xvfb itself (Mesa llvmpipe renders
either way).
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time


def start_xvfb():
    """Start Xvfb on a free display; return the process (or None if DISPLAY is set)."""
    if os.environ.get("DISPLAY"):
        return None
    xvfb = shutil.which("Xvfb")
    if not xvfb:
        raise RuntimeError("no DISPLAY and no Xvfb (Debian package xvfb) to start one")
    r, w = os.pipe()
    proc = subprocess.Popen([xvfb, "-displayfd", str(w), "-screen", "0", "1280x1024x24", "-nolisten", "tcp"],
                            pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    number = b""
    deadline = time.time() + 20
    with os.fdopen(r, "rb") as f:
        while time.time() < deadline:
            ch = f.read(1)
            if not ch or ch == b"\n":
                break
            number += ch
    if not number:
        proc.kill()
        raise RuntimeError("Xvfb did not report a display")
    os.environ["DISPLAY"] = ":" + number.decode().strip()
    return proc


def stop(proc):
    if proc is not None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()


def check():
    import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401
    proc = start_xvfb()
    try:
        from vtkmodules.vtkRenderingCore import vtkRenderWindow, vtkRenderer
        rw = vtkRenderWindow()
        rw.SetOffScreenRendering(1)
        rw.SetSize(8, 8)
        rw.AddRenderer(vtkRenderer())
        rw.Render()
        if not rw.SupportsOpenGL():
            raise RuntimeError("VTK's render window has no usable OpenGL")
        rw.Finalize()
    finally:
        stop(proc)
    print("ok")


def build_volume(req):
    import numpy as np
    from vtkmodules.util import numpy_support
    from vtkmodules.vtkCommonCore import VTK_FLOAT
    from vtkmodules.vtkCommonDataModel import vtkImageData, vtkPiecewiseFunction
    from vtkmodules.vtkCommonMath import vtkMatrix4x4
    from vtkmodules.vtkRenderingCore import vtkColorTransferFunction, vtkVolume, vtkVolumeProperty

    nx, ny, nz = req["dims"]
    values = np.fromfile(req["volume_file"], dtype="<f4")
    if values.size != nx * ny * nz:
        raise RuntimeError("volume file holds %d voxels, expected %d" % (values.size, nx * ny * nz))
    img = vtkImageData()
    img.SetDimensions(nx, ny, nz)
    img.SetSpacing(*req["spacing"])
    img.SetOrigin(*req["origin"])
    arr = numpy_support.numpy_to_vtk(values, deep=True, array_type=VTK_FLOAT)
    arr.SetName("values")
    img.GetPointData().SetScalars(arr)

    colour = vtkColorTransferFunction()
    opacity = vtkPiecewiseFunction()
    pts = req["tf_points"]
    lo = min(p["value"] for p in pts)
    hi = max(p["value"] for p in pts)
    eps = max(1e-6, 1e-6 * (hi - lo))
    last = None
    for p in pts:
        v = p["value"]
        # slitview's jumps are two keys at one value (right-continuous);
        # VTK replaces a point at the same value, so the second moves by eps.
        if last is not None and v <= last:
            v = last + eps
        r, g, b, a = p["rgba"]
        colour.AddRGBPoint(v, r, g, b)
        opacity.AddPoint(v, a)
        last = v
    colour.ClampingOn()
    opacity.ClampingOn()
    prop = vtkVolumeProperty()
    prop.SetColor(colour)
    prop.SetScalarOpacity(opacity)
    prop.SetScalarOpacityUnitDistance(req["opacity_unit_distance"])
    prop.SetInterpolationTypeToLinear()
    prop.ShadeOff()
    prop.IndependentComponentsOn()

    vol = vtkVolume()
    vol.SetProperty(prop)
    m = vtkMatrix4x4()
    for r in range(4):
        for c in range(4):
            m.SetElement(r, c, req["user_matrix"][r][c])
    vol.SetUserMatrix(m)
    return img, vol


def make_mapper(kind, img, req):
    from vtkmodules.vtkRenderingVolume import vtkFixedPointVolumeRayCastMapper
    from vtkmodules.vtkRenderingVolumeOpenGL2 import vtkOpenGLGPUVolumeRayCastMapper

    step = req["sample_distance"]
    if kind == "gpu":
        m = vtkOpenGLGPUVolumeRayCastMapper()
        m.SetInputData(img)
        m.SetBlendModeToComposite()
        m.AutoAdjustSampleDistancesOff()
        m.LockSampleDistanceToInputSpacingOff()
        m.SetSampleDistance(step)
        m.UseJitteringOff()
        settings = {"class": "vtkOpenGLGPUVolumeRayCastMapper", "sample_distance": step,
                    "auto_adjust_sample_distances": False, "jittering": False}
    elif kind == "fixed_point":
        m = vtkFixedPointVolumeRayCastMapper()
        m.SetInputData(img)
        m.SetBlendModeToComposite()
        m.AutoAdjustSampleDistancesOff()
        m.LockSampleDistanceToInputSpacingOff()
        m.SetSampleDistance(step)
        m.SetInteractiveSampleDistance(step)
        m.SetImageSampleDistance(1.0)
        m.SetMinimumImageSampleDistance(1.0)
        m.SetMaximumImageSampleDistance(1.0)
        settings = {"class": "vtkFixedPointVolumeRayCastMapper", "sample_distance": step,
                    "image_sample_distance": 1.0, "auto_adjust_sample_distances": False,
                    "threads": m.GetNumberOfThreads()}
    else:
        raise RuntimeError("unknown mapper " + kind)
    return m, settings


def set_camera(cam, c):
    ex, ey, ez = c["eye"]
    cam.SetPosition(ex, ey, ez)
    cam.SetFocalPoint(ex, ey, ez - 1.0)
    cam.SetViewUp(0.0, 1.0, 0.0)
    cam.SetUseOffAxisProjection(True)
    rel = lambda p: (p[0] - ex, p[1] - ey, p[2] - ez)  # noqa: E731
    cam.SetScreenBottomLeft(*rel(c["lower_left"]))
    cam.SetScreenBottomRight(*rel(c["lower_right"]))
    cam.SetScreenTopRight(*rel(c["upper_right"]))
    cam.SetEyePosition([0.0, 0.0, 0.0])
    cam.SetEyeSeparation(0.0)
    cam.SetClippingRange(c["near_mm"], c["far_mm"])


def run(request_file):
    import numpy as np
    from vtkmodules.vtkCommonCore import vtkUnsignedCharArray, vtkVersion
    from vtkmodules.vtkRenderingCore import vtkRenderWindow, vtkRenderer
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401
    import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401

    with open(request_file) as f:
        req = json.load(f)
    out = req["out_dir"]
    w, h = req["width"], req["height"]
    img, vol = build_volume(req)
    result = {"vtk_version": vtkVersion.GetVTKVersion(), "mappers": {}}
    proc = start_xvfb()
    try:
        for kind in req["mappers"]:
            rw = vtkRenderWindow()
            rw.SetOffScreenRendering(1)
            rw.SetMultiSamples(0)
            rw.SetAlphaBitPlanes(1)
            rw.SetSize(w, h)
            ren = vtkRenderer()
            ren.SetBackground(0.0, 0.0, 0.0)
            ren.SetBackgroundAlpha(0.0)
            rw.AddRenderer(ren)
            mapper, settings = make_mapper(kind, img, req)
            vol.SetMapper(mapper)
            ren.AddVolume(vol)
            cam = ren.GetActiveCamera()
            buf = vtkUnsignedCharArray()

            def render_view(c):
                set_camera(cam, c)
                rw.Render()
                rw.GetRGBACharPixelData(0, 0, w - 1, h - 1, 0, buf)

            # Warm-up: texture upload, shader compilation, threads.
            render_view(req["cameras"][0])
            if "gl" not in result:
                result["gl"] = {"report": rw.ReportCapabilities()[:400]}
            frames = []
            view_times = []
            images = []
            used = 0.0
            for rep in range(max(1, req["reps"])):
                if rep > 0 and used >= req["rep_budget_s"]:
                    break
                frame = 0.0
                for i, c in enumerate(req["cameras"]):
                    t0 = time.perf_counter()
                    render_view(c)
                    dt = time.perf_counter() - t0
                    frame += dt
                    view_times.append(dt)
                    if rep == 0:
                        a = np.frombuffer(memoryview(buf), dtype=np.uint8).reshape(h, w, 4)
                        rgba = (a[::-1].astype(np.float32) / 255.0)  # VTK's row 0 is the bottom
                        name = "%s_view_%02d.npy" % (kind, i)
                        np.save(os.path.join(out, name), np.ascontiguousarray(rgba))
                        images.append(name)
                frames.append(frame)
                used += frame
            s = sorted(frames)
            median = s[len(s) // 2] if len(s) % 2 else 0.5 * (s[len(s) // 2 - 1] + s[len(s) // 2])
            result["mappers"][kind] = {"frame_seconds": frames, "frame_median_s": median, "frame_min_s": s[0],
                                       "reps": len(frames), "view_min_s": min(view_times), "images": images,
                                       "settings": settings}
            print("%s: %.3f s per frame (%d reps)" % (kind, median, len(frames)), flush=True)
            ren.RemoveVolume(vol)
            rw.Finalize()
            del rw, ren
    finally:
        stop(proc)
    with open(os.path.join(out, "result.json"), "w") as f:
        json.dump(result, f, indent=1)


def main():
    if len(sys.argv) == 2 and sys.argv[1] == "--check":
        try:
            check()
        except Exception as e:  # noqa: BLE001 - the reason goes to the caller
            print("VTK unavailable: %s" % e, file=sys.stderr)
            sys.exit(3)
        return
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    run(sys.argv[1])


if __name__ == "__main__":
    main()
