// The viewer in a real browser on real runs: the drawn positions against trajectory.csv, the
// slider, the step and play buttons, a screenshot against known positions, picking a robot, two
// runs on one clock, the communication graph, and the self-contained export.
"use strict";
const fs = require("fs");
const path = require("path");
const b = require("./browser.cjs");

b.run(async () => {
  const args = b.arguments_();
  const work = b.temporaryDirectory("viewer");
  const box2d = path.join(work, "box2d"), ideal = path.join(work, "ideal"), known = path.join(work, "known");
  const consensus = path.join(work, "consensus");
  b.runScenario(args.transport, ["--robots", "300", "--duration", "2", "--replay", "--trajectory", "--out", box2d]);
  b.runScenario(args.transport, ["--robots", "300", "--duration", "3", "--plant", "ideal", "--sample-interval", "0.2",
                                 "--replay", "--out", ideal]);
  // Four large robots that never move (no law, no noise): where the screenshot must show them.
  const spots = [[0.2, 0.25], [0.75, 0.3], [0.5, 0.7], [0.15, 0.85]];
  fs.writeFileSync(path.join(work, "spots.csv"), spots.map((p) => p.join(",")).join("\n") + "\n");
  b.runScenario(args.transport, ["--robots", "4", "--radius", "0.03", "--initial", `file:${path.join(work, "spots.csv")}`,
                                 "--controller", "none", "--sigma", "0", "--plant", "ideal", "--duration", "1",
                                 "--replay", "--out", known]);
  b.runScenario(args.transport, ["--robots", "200", "--duration", "0.6", "--plant", "ideal", "--estimator", "consensus", "--controller", "feedback-local",
                                 "--comm-radius", "0.15", "--replay", "--out", consensus]);
  const browser = await b.launch(args.chromium, "replay");
  let view;
  try {
    // --- one run: positions against trajectory.csv ---------------------------------------------
    view = await b.startView(args.view, [box2d]);
    b.check(/^http:\/\/127\.0\.0\.1:\d+\/$/.test(view.url), `view prints its URL (${view.url})`);
    let { page, problems, requests } = await b.openPage(browser, view.url);
    let state = await b.waitForViewer(page);
    b.check(state.error === null, `the box2d run opens without an error (${state.error})`);
    b.check(state.robots === 300 && state.runs[0].samples === 21, `300 robots, 21 samples (${state.robots}, ${state.runs[0].samples})`);
    const manifest = JSON.parse(fs.readFileSync(path.join(box2d, "replay", "manifest.json"), "utf8"));
    const bound = manifest.error_bounds.position_m;
    b.check(Math.abs(bound - 1 / 65535 / 2) < 1e-15, `the stated position bound is half a 16-bit step (${bound} m)`);
    const rows = b.readCsv(path.join(box2d, "trajectory.csv"));
    for (const k of [0, 7, 20]) {
      state = await page.evaluate((k) => window.swarmfieldViewer.setSample(k), k);
      const drawn = await page.evaluate(() => window.swarmfieldViewer.positions(0));
      const at = rows.filter((r) => Math.abs(r.t - state.time_s) < 1e-6);
      let worst = 0;
      for (const r of at) worst = Math.max(worst, Math.abs(drawn[2 * r.id] - r.x), Math.abs(drawn[2 * r.id + 1] - r.y));
      // trajectory.csv has 7 significant digits: 5e-8 m of its own rounding on a 1 m arena.
      b.check(at.length === 300 && worst <= bound + 1e-7,
              `sample ${k} (t = ${state.time_s} s): drawn positions within ${(worst * 1e6).toFixed(2)} um of trajectory.csv`);
    }

    // --- the slider, the buttons, the cursor ---------------------------------------------------
    const slider = await page.$("#time");
    const box = await slider.boundingBox();
    const scrub = async (fraction) => {
      await page.mouse.click(box.x + 8 + fraction * (box.width - 16), box.y + box.height / 2);
      await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
      return page.evaluate(() => ({ state: window.swarmfieldViewer.state(), positions: window.swarmfieldViewer.positions(0),
                                    label: document.getElementById("time-label").textContent }));
    };
    const early = await scrub(0.25), late = await scrub(0.8);
    b.check(early.state.time_s > 0.3 && early.state.time_s < 0.7 && late.state.time_s > 1.4 && late.state.time_s < 1.8,
            `the slider sets the clock (${early.state.time_s.toFixed(3)} s, then ${late.state.time_s.toFixed(3)} s)`);
    b.check(early.label !== late.label && late.label.startsWith(`t = ${late.state.time_s.toFixed(2)} s`),
            `the time label follows ("${early.label}" -> "${late.label}")`);
    b.check(early.positions.some((v, i) => v !== late.positions[i]), "the drawn positions change");
    b.check(early.state.cursor_x_px !== null && late.state.cursor_x_px > early.state.cursor_x_px + 50,
            `the curve's cursor moves right (${early.state.cursor_x_px} -> ${late.state.cursor_x_px} px)`);
    const cursorBox = await page.$eval("#cursor", (c) => { const r = c.getBoundingClientRect(); return { x: r.left + r.width / 2, hidden: c.hidden }; });
    b.check(!cursorBox.hidden && Math.abs(cursorBox.x - late.state.cursor_x_px) < 2, "the cursor line is drawn where the hook says");
    const before = late.state.runs[0].sample;
    await page.click("#step-forward");
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    state = await page.evaluate(() => window.swarmfieldViewer.state());
    b.check(state.runs[0].sample === before + 1, `step forward: sample ${before} -> ${state.runs[0].sample}`);
    await page.click("#step-back");
    await page.click("#step-back");
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    state = await page.evaluate(() => window.swarmfieldViewer.state());
    b.check(state.runs[0].sample === before - 1, `step back twice: sample ${state.runs[0].sample}`);
    await page.evaluate(() => window.swarmfieldViewer.seek(0));
    await page.select("#speed", "2");
    await page.click("#play");
    await new Promise((r) => setTimeout(r, 600));
    await page.click("#play");
    // A loaded host may take a frame or two to run the click's handler: wait for two frames first.
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    state = await page.evaluate(() => window.swarmfieldViewer.state());
    b.check(!state.playing && state.time_s > 0.3, `play at 2x, then pause: t = ${state.time_s.toFixed(2)} s`);
    // Every panel on, and the other colourings, draw without an error.
    for (const id of ["#show-arrows"]) await page.click(id);
    for (const mode of ["type", "state", "speed"]) {
      await page.select("#color-by", mode);
      await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    }
    await page.select("#metric", "mean_speed");
    await page.evaluate(() => new Promise((r) => setTimeout(r, 100)));
    state = await page.evaluate(() => window.swarmfieldViewer.state());
    b.check(state.error === null, "arrows, colourings and another curve draw without an error");
    b.check(requests.every((u) => u.startsWith(view.url)), `every request went to ${view.url} (${requests.length} requests)`);
    b.check(problems.length === 0, `no console error or failed request (${problems.join("; ")})`);
    await page.close();
    await b.stopView(view);

    // --- a screenshot against known positions, and picking a robot, with each renderer -----------
    view = await b.startView(args.view, [known]);
    for (const renderer of ["gl", "cpu"]) {
      ({ page, problems } = await b.openPage(browser, `${view.url}?renderer=${renderer}`));
      state = await b.waitForViewer(page);
      b.check(state.error === null && state.robots === 4 && state.renderer === renderer,
              `${renderer}: the four-robot run opens (${state.error}, renderer ${state.renderer})`);
      await page.select("#color-by", "state");
      await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
      const rect = await page.evaluate(() => window.swarmfieldViewer.arenaRect(0));
      const shot = b.decodePng(await page.screenshot({ type: "png" }));
      const toPage = ([x, y]) => [rect.left + (x / 1.0) * rect.width, rect.top + (1 - y / 1.0) * rect.height];
      const near = (rgb, ref, tolerance) => rgb.every((v, i) => Math.abs(v - ref[i]) <= tolerance);
      const blue = [31, 119, 180], white = [255, 255, 255];
      for (const spot of spots) {
        const [px, py] = toPage(spot);
        const r = 0.03 * rect.width;
        b.check(near(shot.pixel(px, py), blue, 30) && near(shot.pixel(px + 0.5 * r, py - 0.5 * r), blue, 30),
                `${renderer}: a robot is drawn at (${spot}) m, pixel (${px.toFixed(0)}, ${py.toFixed(0)}): ` +
                `${shot.pixel(px, py)}, and half a radius off its centre`);
        b.check(near(shot.pixel(px + 1.6 * r, py), white, 8) && near(shot.pixel(px, py + 1.6 * r), white, 8),
                `${renderer}: ... and not beyond it (1.6 radii away is white: ${shot.pixel(px + 1.6 * r, py)})`);
      }
      for (const empty of [[0.5, 0.4], [0.85, 0.8], [0.3, 0.5]]) {
        const [px, py] = toPage(empty);
        b.check(near(shot.pixel(px, py), white, 8), `${renderer}: nothing is drawn at (${empty}) m (${shot.pixel(px, py)})`);
      }
      const edge = shot.pixel(rect.left + rect.width / 2, rect.top);
      b.check(edge.every((v) => v < 150), `${renderer}: the arena's edge is on the rectangle the hook reports (${edge})`);
      const [cx, cy] = toPage(spots[2]);
      await page.mouse.click(cx, cy);
      await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
      state = await page.evaluate(() => window.swarmfieldViewer.state());
      const info = await page.$eval(".run .info", (e) => e.textContent);
      b.check(state.selected === 2 && info.startsWith("robot 2 ") && info.includes("x = 0.5000 m") && info.includes("moving"),
              `${renderer}: clicking robot 2 selects it ("${info}")`);
      b.check(problems.length === 0, `${renderer}: no console error or failed request (${problems.join("; ")})`);
      await page.close();
    }
    await b.stopView(view);

    // --- two runs on one clock -----------------------------------------------------------------
    view = await b.startView(args.view, [box2d, ideal]);
    ({ page, problems } = await b.openPage(browser, view.url));
    state = await b.waitForViewer(page);
    b.check(state.error === null && state.runs.length === 2, `box2d and ideal side by side (${state.error})`);
    b.check(Math.abs(state.end_s - 3) < 1e-9, `the clock spans the longer run (${state.end_s} s)`);
    state = await page.evaluate(() => window.swarmfieldViewer.seek(1.5));
    b.check(Math.abs(state.runs[0].time_s - 1.5) < 1e-9 && Math.abs(state.runs[1].time_s - 1.4) < 1e-9,
            `at t = 1.5 s: box2d shows 1.5 s, ideal (0.2 s samples) its last sample before, 1.4 s (${state.runs.map((r) => r.time_s)})`);
    state = await page.evaluate(() => window.swarmfieldViewer.seek(2.6));
    b.check(Math.abs(state.runs[0].time_s - 2) < 1e-9 && Math.abs(state.runs[1].time_s - 2.6) < 1e-9,
            `after the box2d run's end it stays at its last sample (${state.runs.map((r) => r.time_s)})`);
    b.check(problems.length === 0, `no console error or failed request (${problems.join("; ")})`);
    await page.close();
    await b.stopView(view);

    // --- the communication graph ---------------------------------------------------------------
    const cm = JSON.parse(fs.readFileSync(path.join(consensus, "replay", "manifest.json"), "utf8"));
    const linkBytes = fs.statSync(path.join(consensus, "replay", "links.u32")).size;
    b.check(cm.streams.links && linkBytes > 0, `a consensus run records its links (${linkBytes / 8} in all)`);
    view = await b.startView(args.view, [consensus]);
    for (const renderer of ["gl", "cpu"]) {
      ({ page, problems } = await b.openPage(browser, `${view.url}?renderer=${renderer}`));
      state = await b.waitForViewer(page);
      const withLinks = b.decodePng(await page.screenshot({ type: "png" }));
      await page.click("#show-links");
      await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
      const withoutLinks = b.decodePng(await page.screenshot({ type: "png" }));
      const arena = await page.evaluate(() => window.swarmfieldViewer.arenaRect(0));
      let darker = 0;
      for (let y = arena.top + 2; y < arena.top + arena.height - 2; y += 3)
        for (let x = arena.left + 2; x < arena.left + arena.width - 2; x += 3)
          if (withLinks.pixel(x, y)[0] + 30 < withoutLinks.pixel(x, y)[0]) darker++;
      b.check(state.error === null && darker > 200,
              `${renderer}: the links are drawn, and go with the toggle (${darker} pixels darker with them)`);
      b.check(problems.length === 0, `${renderer}: no console error or failed request (${problems.join("; ")})`);
      await page.close();
    }
    await b.stopView(view);

    // --- one self-contained file ----------------------------------------------------------------
    const html = path.join(work, "known.html");
    require("child_process").execFileSync(args.view, [known, "--export-html", html], { stdio: "ignore" });
    ({ page, problems, requests } = await b.openPage(browser, "file://" + html));
    state = await b.waitForViewer(page);
    const exported = await page.evaluate(() => window.swarmfieldViewer.positions(0));
    b.check(state.error === null && exported.length === 8 && Math.abs(exported[4] - 0.5) < 1e-4,
            `--export-html opens from a file, with the same positions (${state.error})`);
    b.check(requests.length === 1, `... and asks for nothing but itself (${requests.join(", ")})`);
    b.check(problems.length === 0, `no console error (${problems.join("; ")})`);
    await page.close();
  } finally {
    if (view) await b.stopView(view);
    await b.closeBrowser(browser);
    fs.rmSync(work, { recursive: true, force: true });
  }
});
