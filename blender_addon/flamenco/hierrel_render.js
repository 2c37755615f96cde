// SPDX-License-Identifier: MIT
// Flamenco job type "HierRel render": renders a folder of hierrel scene files on
// the farm, one task per shard, each running blender_addon/render_farm.py headless.
// Install: copy into the Manager's `scripts/` folder and restart it (docs/blender.md).

const JOB_TYPE = {
  label: "HierRel render",
  description: "FID-protocol and perspective renders of hierrel scenes, sharded across workers",
  settings: [
    { key: "scenes", type: "string", subtype: "dir_path", required: true,
      description: "Folder of hierrel scene / scene-set JSON files (shared storage)" },
    { key: "out", type: "string", subtype: "dir_path", required: true,
      description: "Output folder: fid/<id>.png and view/<id>.png" },
    { key: "script", type: "string", subtype: "file_path", required: true,
      description: "Path of blender_addon/render_farm.py on the workers" },
    { key: "shards", type: "int32", default: 8, required: true, description: "Number of tasks" },
    { key: "views", type: "string", default: "fid,view", description: "fid, view or both" },
    { key: "engine", type: "string", choices: ["workbench", "cycles"], default: "workbench" },
    { key: "samples", type: "int32", default: 32, description: "Cycles samples" },
    { key: "glb", type: "string", subtype: "dir_path", default: "",
      description: "Optional folder of <id>.glb rooms (hierrel export) for the perspective view" },
  ],
};

function compileJob(job) {
  const s = job.settings;
  if (s.shards < 1) throw "shards must be at least 1";
  for (let i = 0; i < s.shards; i++) {
    const task = author.Task(`render-${i}-of-${s.shards}`, "blender");
    const args = [
      "-b", "--factory-startup", "--python-exit-code", "1", "-P", s.script, "--",
      "--scenes", s.scenes, "--out", s.out, "--views", s.views,
      "--engine", s.engine, "--samples", String(s.samples), "--shard", `${i}/${s.shards}`,
    ];
    if (s.glb) args.push("--glb", s.glb);
    task.addCommand(author.Command("exec", { exe: "{blender}", args: args }));
    job.addTask(task);
  }
}
