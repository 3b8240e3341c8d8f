/* The assignment editor's 3D preview of the start and target formations: each
 * .preview-3d element carries its points (data-points, [[x,y,z], ...] metres) and one colour
 * (data-rgb); the drawing is the formation studio's DroneScene (web/static/studio/scene.js),
 * not a second viewer. Without JavaScript or WebGL the formations' table below stays. */
import { DroneScene } from "../studio/scene.js";

for (const box of document.querySelectorAll(".preview-3d")) {
  const points = JSON.parse(box.dataset.points);
  const rgb = JSON.parse(box.dataset.rgb);
  try {
    new DroneScene(box).show(points, points.map(() => rgb));
  } catch (err) {
    box.textContent = `The 3D view needs WebGL (${err.message}).`;
  }
}
