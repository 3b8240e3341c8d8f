/* The assignment editor's 3D preview: the start and the target formation in one view, each
 * in its colour. The .preview-3d element carries the points (data-points, [[x,y,z], ...]
 * metres, start then target) and a colour per point (data-colors, [[r,g,b], ...] 0..255); the
 * drawing is the formation studio's DroneScene (web/static/studio/scene.js), not a second
 * viewer. Without JavaScript or WebGL the formations' table below stays. */
import { DroneScene } from "../studio/scene.js";

for (const box of document.querySelectorAll(".preview-3d")) {
  try {
    new DroneScene(box).show(JSON.parse(box.dataset.points), JSON.parse(box.dataset.colors));
  } catch (err) {
    box.textContent = `The 3D view needs WebGL (${err.message}).`;
  }
}
