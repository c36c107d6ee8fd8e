// SPDX-License-Identifier: GPL-3.0-or-later
//
// Flamenco job type "Mixed Media Batch": render a folder of photos as mixed-media paintings with a
// Mixed Media node tree of the submitted .blend file, one Blender task per chunk of photos.
// Install: copy this file into the `scripts` folder beside flamenco-manager and restart the Manager.
//
// Each task runs the README's headless line over its chunk:
//   blender -b -y --disable-autoexec FILE.blend --python-exit-code 1 --python-expr "import mixmedia.addon.render as r; r.farm_chunk(…, 'K/N', …)"
// which is `python -m mixmedia.addon.render FILE.blend -i PHOTOS -o FOLDER --chunk K/N` in a Blender binary.
// Chunk K of N is worked out on the worker from the photo list (folders and patterns expanded in name
// order), so every photo is in exactly one chunk; a chunk skips photos already rendered the same way,
// so a requeued task goes on where it stopped.

const JOB_TYPE = {
    label: "Mixed Media Batch",
    description: "Render photos as mixed-media paintings with a node tree of this file, a chunk of photos per task",
    settings: [
        // Settings for artists to determine:
        { key: "photos", type: "string", subtype: "file_path", required: true, visible: "submission",
          description: "Folder of photos, or a pattern such as //shots/*.jpg (relative to the .blend file with //)" },
        { key: "output_folder", type: "string", subtype: "dir_path", required: true, visible: "submission",
          description: "Folder the renders are written into, as <photo name>.<format>" },
        { key: "chunk_size", type: "int32", default: 8, propargs: {min: 1}, visible: "submission",
          description: "Number of photos one Blender task renders" },
        { key: "tree", type: "string", default: "", visible: "submission",
          description: "Mixed Media node tree to render with (empty: the file's only one)" },
        { key: "format", type: "string", choices: ["png", "jpg", "tif"], default: "png", visible: "submission",
          description: "File type of the renders" },

        // Automatically evaluated settings (in Blender, when the job is submitted):
        { key: "photos_path", type: "string", editable: false, eval: "str(abspath(settings.photos))",
          description: "The photos, as an absolute folder or pattern" },
        { key: "output_path", type: "string", editable: false, eval: "str(abspath(settings.output_folder))",
          description: "The output folder, as an absolute path" },
        { key: "photo_count", type: "int32", visible: "hidden",
          eval: "__import__('mixmedia.nodes.apps.batch', fromlist=['count_photos']).count_photos(str(abspath(settings.photos)))",
          description: "Number of photos the job is split by" },
        { key: "blendfile", type: "string", required: true, visible: "web", description: "Path of the Blend file to render with" },
    ]
};

function compileJob(job) {
    const settings = job.settings;
    const count = settings.photo_count;
    if (!(count > 0)) {
        throw `mixmedia: no photos in ${settings.photos_path}`;
    }
    if (!(settings.chunk_size >= 1)) {
        throw `mixmedia: chunk_size must be at least 1, got ${settings.chunk_size}`;
    }
    const folderTask = author.Task("make-output-folder", "file-management");
    folderTask.addCommand(author.Command("make-directory", { path: settings.output_path }));
    job.addTask(folderTask);

    const chunks = Math.ceil(count / settings.chunk_size);
    for (let k = 1; k <= chunks; k++) {
        const task = author.Task(`mixmedia-${k}-of-${chunks}`, "blender");
        task.addCommand(author.Command("blender-render", {
            exe: "{blender}",
            exeArgs: "{blenderArgs}",
            argsBefore: ["--disable-autoexec"],  // after the -y of {blenderArgs}, before the file: never run its code
            blendfile: settings.blendfile,
            args: [
                "--python-exit-code", "1",
                "--python-expr", chunkExpression(settings, `${k}/${chunks}`),
            ],
        }));
        task.addDependency(folderTask);
        job.addTask(task);
    }
}

// The Python expression a task runs in Blender: mixmedia's farm_chunk on chunk "K/N".
function chunkExpression(settings, chunk) {
    const args = [settings.photos_path, settings.output_path, chunk, settings.tree || "", settings.format || "png"];
    return `import mixmedia.addon.render as r; r.farm_chunk(${args.map(pythonString).join(", ")})`;
}

// A JSON string is also a Python string literal (the same escapes for quotes, backslashes and control characters).
function pythonString(text) {
    return JSON.stringify(String(text));
}
