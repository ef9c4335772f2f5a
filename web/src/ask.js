// The ask box's words: the structured parse of GET .../query as an indented outline, the goal
// pose of GET .../goal, and a suggestion put in place of the word the server did not understand.

const ORDINALS = ['', 'first', 'second', 'third', 'fourth', 'fifth', 'sixth', 'seventh',
                  'eighth', 'ninth', 'tenth'];

function ordinalWord(n) {
  return ORDINALS[n] ?? `${n}th`;
}

/** One noun phrase on one line: "the second nearest cups [class cup, plural]". */
function nounLine(np) {
  const words = [];
  if (np.determiner && np.determiner !== 'none') words.push(np.determiner);
  if (np.ordinal > 0) words.push(ordinalWord(np.ordinal));
  if (np.superlative && np.superlative !== 'none') words.push(np.superlative);
  words.push(np.head_words || np.head_class);
  const notes = [`class ${np.head_class}`];
  if (np.plural) notes.push('plural');
  return `${words.join(' ')} [${notes.join(', ')}]`;
}

function nounLines(np, depth, out) {
  const pad = '  '.repeat(depth);
  for (const ref of np.reference ?? []) {
    out.push(`${pad}counted from: ${nounLine(ref)}`);
    nounLines(ref, depth + 1, out);
  }
  for (const rel of np.relations ?? []) {
    const how = rel.words && rel.words !== rel.relation ? `${rel.relation} ("${rel.words}")`
                                                        : rel.relation;
    if (rel.region) {
      out.push(`${pad}${how}: region ${rel.region}`);
      continue;
    }
    const args = rel.objects ?? [];
    if (args.length === 0) {
      out.push(`${pad}${how}`);
    }
    args.forEach((arg, i) => {
      out.push(`${pad}${i === 0 ? how : 'and'}: ${nounLine(arg)}`);
      nounLines(arg, depth + 1, out);
    });
    for (const from of rel.seen_from ?? []) {
      out.push(`${pad}  as seen from: ${nounLine(from)}`);
      nounLines(from, depth + 2, out);
    }
  }
}

/**
 * The parse ({order, goal, targets_region, region, object, corrections}) as lines: the order,
 * the object or region it denotes with its relations indented under it, and the corrected typos.
 */
export function parseOutline(parse) {
  const out = [];
  if (parse.order) out.push(`order: ${parse.order}${parse.goal ? ' (a goal)' : ''}`);
  if (parse.targets_region) {
    out.push(`region: ${parse.region}`);
  } else if (parse.object) {
    out.push(`object: ${nounLine(parse.object)}`);
    nounLines(parse.object, 1, out);
  }
  for (const c of parse.corrections ?? []) {
    out.push(`read "${c.written}" as "${c.read_as}" (word ${c.position})`);
  }
  return out;
}

/** The pose of a goal answer (GET .../goal): {position: [x, y, z] (m), yaw (rad)}. */
export function goalPose(answer) {
  return { position: answer.goal.position, yaw: answer.goal.yaw };
}

/**
 * `phrase` with the word the server did not understand ({word, offset}: its characters from
 * `offset`) replaced by `suggestion`; null when the word is not found in the phrase.
 */
export function replaceWord(phrase, failed, suggestion) {
  const word = failed.word ?? '';
  if (!word) return null;
  let at = -1;
  const offset = failed.offset ?? -1;
  if (offset >= 0 && phrase.slice(offset, offset + word.length).toLowerCase() ===
      word.toLowerCase()) {
    at = offset;
  } else {
    at = phrase.toLowerCase().indexOf(word.toLowerCase());
  }
  if (at < 0) return null;
  return phrase.slice(0, at) + suggestion + phrase.slice(at + word.length);
}
