// The window loop: GLFW through GlContext, Dear ImGui with its GLFW and
// OpenGL 3 backends, the ViewerCore updated once per interface frame.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <malloc.h>
#include <thread>

#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include "Redraw.h"
#include "Textures.h"
#include "Ui.h"
#include "slitview/gl/GlApi.h"
#include "slitview/gl/GlContext.h"
#include "slitview/renderer/Error.h"
#include "slitview/viewer/ScriptRunner.h"
#include "slitview/viewer/Viewer.h"

namespace slitview::viewer {

bool displayAvailable(std::string* why) {
  const char* d = std::getenv("DISPLAY");
  const char* w = std::getenv("WAYLAND_DISPLAY");
  if ((d && *d) || (w && *w)) return true;
  if (why) *why = "DISPLAY is not set";
  return false;
}

std::string noDisplayMessage(const std::string& why) {
  return concat("slitview view: no display (", why,
                "): the viewer needs a window. On a headless machine run it under a virtual X server, e.g. "
                "`xvfb-run -a -s \"-screen 0 1600x1000x24\" slitview view ...`, or use the batch commands "
                "(slitview render, slitview simulate)");
}

namespace {

void layout(ViewerCore& core, Ui& ui) {
  ImGuiIO& io = ImGui::GetIO();
  ImGui::SetNextWindowPos(ImVec2(0, 0));
  ImGui::SetNextWindowSize(io.DisplaySize);
  ImGui::Begin("slitview", nullptr,
               ImGuiWindowFlags_NoTitleBar | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoMove |
                   ImGuiWindowFlags_NoCollapse | ImGuiWindowFlags_NoBringToFrontOnFocus | ImGuiWindowFlags_NoScrollbar |
                   ImGuiWindowFlags_NoBackground);  // glClear paints it: no full-window blended quad
  const float controlsW = 370.0f;
  const float statusH = 22.0f;
  ImGui::BeginChild("controls", ImVec2(controlsW, io.DisplaySize.y - 2 * ImGui::GetStyle().WindowPadding.y - statusH), true);
  drawControls(core, ui);
  ImGui::EndChild();
  ImGui::SameLine();
  ImGui::BeginGroup();
  ImVec2 avail = ImGui::GetContentRegionAvail();
  avail.y -= statusH;
  const float gap = ImGui::GetStyle().ItemSpacing.x;
  ImVec2 pane((avail.x - gap) * 0.5f, (avail.y - ImGui::GetStyle().ItemSpacing.y) * 0.5f);
  ImGuiWindowFlags pf = ImGuiWindowFlags_NoScrollbar | ImGuiWindowFlags_NoScrollWithMouse;
  ImGui::BeginChild("scene", pane, true, pf);
  drawScenePane(core, ui);
  ImGui::EndChild();
  ImGui::SameLine();
  ImGui::BeginChild("frames", pane, true, pf);
  drawFramesPane(core, ui);
  ImGui::EndChild();
  ImGui::BeginChild("eye", pane, true, pf);
  drawEyePane(core, ui);
  ImGui::EndChild();
  ImGui::SameLine();
  ImGui::BeginChild("top", pane, true, pf);
  drawTopPane(core, ui);
  ImGui::EndChild();
  ImGui::EndGroup();
  // Status line.
  if (!ui.message.empty() && core.secondsSinceStart() < ui.messageUntil)
    ImGui::TextColored(ImVec4(1, 0.75f, 0.35f, 1), "%s", ui.message.c_str());
  else
    ImGui::TextDisabled("%s | %s | %s | frame %.1f ms", core.state.volumeSpec.c_str(), core.state.display.name.c_str(),
                        core.refined() ? "refined" : "refining", ui.lastFrameMs);
  ImGui::End();
  drawHelp(ui);
}

// Input since the last drawn frame: set by GLFW callbacks that Dear ImGui's
// GLFW backend chains to (they are installed before it), so the window
// redraws only when something happened.
bool g_input = false;
void markInput() { g_input = true; }

void installActivityCallbacks(GLFWwindow* w) {
  glfwSetCursorPosCallback(w, [](GLFWwindow*, double, double) { markInput(); });
  glfwSetMouseButtonCallback(w, [](GLFWwindow*, int, int, int) { markInput(); });
  glfwSetScrollCallback(w, [](GLFWwindow*, double, double) { markInput(); });
  glfwSetKeyCallback(w, [](GLFWwindow*, int, int, int, int) { markInput(); });
  glfwSetCharCallback(w, [](GLFWwindow*, unsigned) { markInput(); });
  glfwSetWindowFocusCallback(w, [](GLFWwindow*, int) { markInput(); });
  glfwSetCursorEnterCallback(w, [](GLFWwindow*, int) { markInput(); });
  glfwSetFramebufferSizeCallback(w, [](GLFWwindow*, int, int) { markInput(); });
  glfwSetWindowRefreshCallback(w, [](GLFWwindow*) { markInput(); });
}

// What the window shows, apart from input: when it is unchanged since the
// last drawn frame (and there was no input), the frame is not drawn. Kept
// cheap: serials, flags, the state's keys.
std::string shownSignature(ViewerCore& core, const Ui& ui) {
  auto serial = [](const auto& p) { return p ? p->serial : 0; };
  return concat(serial(core.frames()), '/', serial(core.view()), '/', serial(core.scene()), '/', serial(core.eye()), '/',
                core.framesBusy(), core.sceneBusy(), core.loadingVolume(), core.refined(), '/', core.error(), '/',
                core.volumeError(), '/', ui.help, ui.message, core.secondsSinceStart() < ui.messageUntil, '/',
                core.state.framesKey(), '/', core.state.sceneKey(), '/', core.state.viewKey(), '/', core.state.eyeKey(), '/',
                core.state.rotateYDeg, ',', core.state.rotateXDeg);
}

std::vector<Command> startupCommands(const ViewerOptions& o) {
  std::vector<Command> cmds;
  if (!o.script.empty()) cmds = readScript(o.script);
  if (!o.record.empty()) {
    cmds.push_back(parseCommand("wait", 0, "--record"));
    Command r;
    r.kind = CommandKind::Record;
    r.arg = o.record;
    r.count = o.recordPositions;
    r.text = "record " + o.record;
    cmds.push_back(r);
  }
  if (!o.screenshot.empty()) {
    cmds.push_back(parseCommand("wait", 0, "--screenshot"));
    if (o.afterFrames > 0) cmds.push_back(parseCommand(concat("frames ", o.afterFrames), 0, "--after-frames"));
    Command s;
    s.kind = CommandKind::Screenshot;
    s.arg = o.screenshot;
    s.text = "screenshot " + o.screenshot;
    cmds.push_back(s);
    cmds.push_back(parseCommand("quit", 0, "--screenshot"));
  }
  return cmds;
}

}  // namespace

int runViewer(const ViewerOptions& options, const Services& services) {
#ifdef M_MMAP_THRESHOLD
  // Keep freed image buffers (frames, eye views: several MB each, made many
  // times a second while something is dragged) in the heap instead of
  // giving them back to the kernel and faulting fresh pages in each time.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
#endif
  std::string why;
  if (!displayAvailable(&why)) {
    std::fprintf(stderr, "%s\n", noDisplayMessage(why).c_str());
    return 2;
  }
  // The script is read before anything opens: a bad line is a usage error at once.
  std::vector<Command> commands = startupCommands(options);
  std::unique_ptr<gl::GlContext> context;
  try {
    context = gl::GlContext::create(gl::Backend::GLFW, options.windowWidth, options.windowHeight, true);
  } catch (const SettingsError& e) {
    std::fprintf(stderr, "%s\n", noDisplayMessage(e.what()).c_str());
    return 2;
  }
  auto* window = static_cast<GLFWwindow*>(context->nativeWindow());
  glfwSetWindowTitle(window, "slitview view");
  glfwSwapInterval(0);  // frames are paced below; Xvfb has no vertical sync anyway
  auto glInfo = context->info();

  ViewerCore core(services, options.state);
  std::fprintf(stderr, "slitview view: window on %s (%s); method %s%s\n", glInfo.renderer.c_str(), glInfo.version.c_str(),
               core.state.resolvedMethod().c_str(),
               core.state.method == "auto" ? (" (" + core.autoWhy() + ")").c_str() : "");
  Ui ui;
  ScriptRunner script(std::move(commands), core, [&](const std::filesystem::path& f) { ui.screenshotRequest = f.string(); });
  const bool scripted = !options.script.empty() || !options.screenshot.empty() || !options.record.empty();

  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini next to the user's files
  ImGui::StyleColorsDark();
  installActivityCallbacks(window);
  ImGui_ImplGlfw_InitForOpenGL(window, true);
  if (!ImGui_ImplOpenGL3_Init("#version 330")) {
    std::fprintf(stderr, "slitview view: Dear ImGui's OpenGL 3 backend could not start on this context\n");
    return 2;
  }

  int exitCode = 0;
  PartialRedraw redraw;
  {
    int fbw = 0, fbh = 0;
    glfwGetFramebufferSize(window, &fbw, &fbh);
    redraw.drawDirectly(backBufferKept(fbw, fbh, [](void* w) { glfwSwapBuffers(static_cast<GLFWwindow*>(w)); }, window));
  }
  std::fprintf(stderr, "slitview view: redrawing what changed %s\n",
               redraw.direct() ? "in the window's back buffer (it keeps its pixels)" : "in an offscreen copy");
  const double framePeriod = 1.0 / 60.0;
  auto last = Clock::now();
  bool drewLast = false;
  int extraFrames = 2;  // frames still drawn after a change (Dear ImGui settles input over a frame or two)
  std::string shown;
  while (!glfwWindowShouldClose(window) && !ui.quit) {
    auto t0 = Clock::now();
    glfwPollEvents();
    core.update();
    if (scripted) {
      auto st = script.step();
      if (st == ScriptRunner::Status::Failed) {
        std::fprintf(stderr, "slitview view: error: %s\n", script.message().c_str());
        exitCode = script.exitCode();
        break;
      }
      if (st == ScriptRunner::Status::Quit) ui.quit = true;
      core.update();  // what the script changed goes out this frame
    }
    // Draw only when something changed: input, a new output of a worker, a
    // state change (a script's), a message, a screenshot; otherwise the
    // interface leaves the cores to the workers.
    std::string now = shownSignature(core, ui);
    bool changed = g_input || now != shown || !ui.screenshotRequest.empty() || (scripted && script.needsDrawnFrames());
    g_input = false;
    if (changed) extraFrames = 2;
    if (!changed && extraFrames == 0) {
      drewLast = false;
      double left = framePeriod - std::chrono::duration<double>(Clock::now() - t0).count();
      if (left > 0) std::this_thread::sleep_for(std::chrono::duration<double>(left));
      continue;
    }
    if (!changed) --extraFrames;
    shown = std::move(now);
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    handleShortcuts(core, ui);
    layout(core, ui);
    ImGui::Render();
    int fbw = 0, fbh = 0;
    glfwGetFramebufferSize(window, &fbw, &fbh);
    // Only what changed, into the back buffer or the offscreen copy (Redraw.h).
    redraw.render(ImGui::GetDrawData(), fbw, fbh, ImVec4(0.06f, 0.06f, 0.06f, 1.0f));  // the dark style's window background
    if (!ui.screenshotRequest.empty()) {
      try {
        std::filesystem::path f(ui.screenshotRequest);
        if (f.has_parent_path()) std::filesystem::create_directories(f.parent_path());
        writeImage(f, readWindow(fbw, fbh));
        std::fprintf(stderr, "slitview view: screenshot %s\n", ui.screenshotRequest.c_str());
      } catch (const std::exception& e) {
        std::fprintf(stderr, "slitview view: error: screenshot: %s\n", e.what());
        if (scripted) exitCode = 3, ui.quit = true;
      }
      ui.screenshotRequest.clear();
    }
    context->swapBuffers();
    auto t1 = Clock::now();
    ui.lastWorkMs = std::chrono::duration<double, std::milli>(t1 - t0).count();
    ui.lastFrameMs = std::chrono::duration<double, std::milli>(t1 - last).count();
    last = t1;
    // A frame after skipped ones: its interval is the idle time, not a frame time.
    core.logInterfaceFrame(ui.lastFrameMs, ui.lastWorkMs, !drewLast, redraw.redrawnShare());
    drewLast = true;
    double left = framePeriod - std::chrono::duration<double>(Clock::now() - t0).count();
    if (left > 0) std::this_thread::sleep_for(std::chrono::duration<double>(left));
  }
  if (!options.stats.empty()) {
    std::ofstream f(options.stats);
    f << core.statsJson().dump(1) << "\n";
    if (!f) std::fprintf(stderr, "slitview view: error: %s: cannot write the stats\n", options.stats.c_str());
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  return exitCode;
}

}  // namespace slitview::viewer
