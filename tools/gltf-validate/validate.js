// Usage: node validate.js FILE.glb — runs the Khronos glTF validator; prints one JSON line
// {errors, warnings, infos, hints, morphTargets, animations, messages}; exit 0 only with no
// errors and no warnings.
const fs = require('fs');
const validator = require('gltf-validator');
const file = process.argv[2];
validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {uri: file, externalResourceFunction: () => Promise.reject(new Error('no external resources'))})
  .then((r) => {
    const i = r.issues;
    console.log(JSON.stringify({errors: i.numErrors, warnings: i.numWarnings, infos: i.numInfos, hints: i.numHints,
      morphTargets: r.info.hasMorphTargets, animations: r.info.animationCount, messages: i.messages.slice(0, 10)}));
    process.exit(i.numErrors === 0 && i.numWarnings === 0 ? 0 : 1);
  })
  .catch((e) => { console.log(JSON.stringify({error: String(e)})); process.exit(2); });
