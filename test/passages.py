# Copyright 2026 gesture_synth maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Passages of continuous speech for each espeak-ng voice: speech the models never heard.

The three sentences of ``conftest.PAUSED_SENTENCES`` (each followed by 1 s of silence) test
the pauses; inside them there is only 3–11 s of interior speech (at least 0.5 s from any
pause) per voice, too little to tell a model from an ablation: an interior r over a few
seconds varies by ±0.2 from one seed to the next. A passage is those sentences and
ten more, read one after another with the short gap of connected speech (:data:`GAP_S`,
under the 0.5 s a pause needs), about 30–60 s per voice, like a cross-validation fold of
the ZEGGS take.
"""

import pathlib

import numpy as np

from conftest import espeak, PAUSED_SENTENCES

#: Silence between two sentences of a passage [s] (connected speech, not a pause).
GAP_S = 0.3

#: Ten more sentences per voice, after its PAUSED_SENTENCES.
_MORE = {
    'en-us': ['Robots that move their arms while they talk are easier to follow.',
              'Yesterday the museum opened a new hall for old maps and ships.',
              'Nobody expected the concert to end so early, but it did.',
              'If you press the red button twice, the door will open slowly.',
              'My brother lives in a small town near the mountains with his two dogs.',
              'The library closes at six on Fridays and opens late on Sundays.',
              'She painted the kitchen bright yellow and hung the plants by the window.',
              'We could take the early train and be there before lunch.',
              'Every spring the river floods the fields below the old mill.',
              'Please bring the blue folder and the keys to the meeting room.'],
    'en-gb': ['The garden was full of roses when we arrived in June.',
              'He forgot his wallet at the station and had to walk back.',
              'Our neighbours are building a shed at the bottom of their garden.',
              'The bus was late again, so I missed the start of the film.',
              'Could you turn the music down a little, the baby is asleep?',
              'We spent the whole weekend by the sea, reading and walking.',
              'The old bridge over the canal was closed for repairs all winter.',
              'My sister bakes the best scones in the village.',
              'It rained so hard that the match was stopped after twenty minutes.',
              'Remember to post the letter before the shop closes at five.'],
    'de': ['Mein Bruder wohnt in einer kleinen Stadt in den Bergen.',
           'Die Bibliothek schließt am Freitag schon um sechs Uhr.',
           'Wir haben den ganzen Nachmittag im Garten gearbeitet.',
           'Der Zug nach Berlin hatte heute zwanzig Minuten Verspätung.',
           'Im Frühling blühen die Kirschbäume am Ufer des Flusses.',
           'Kannst du mir bitte das Salz und den Pfeffer geben?',
           'Am Wochenende fahren wir mit den Kindern an den See.',
           'Das Museum zeigt eine neue Ausstellung über alte Schiffe.',
           'Meine Großmutter backt jeden Sonntag einen Apfelkuchen.',
           'Vergiss nicht, die Fenster zu schließen, bevor du gehst.'],
    'fr': ['Mon frère habite dans un petit village près des montagnes.',
           'La bibliothèque ferme à six heures le vendredi.',
           'Nous avons passé tout le week-end au bord de la mer.',
           'Le train pour Paris avait vingt minutes de retard ce matin.',
           'Au printemps, les cerisiers fleurissent le long de la rivière.',
           'Peux-tu me passer le sel et le poivre, s\'il te plaît?',
           'Ma grand-mère prépare une tarte aux pommes chaque dimanche.',
           'Le musée présente une nouvelle exposition sur les vieux navires.',
           'Les enfants ont joué dans le jardin jusqu\'au coucher du soleil.',
           'N\'oublie pas de fermer les fenêtres avant de partir.'],
    'es': ['Mi hermano vive en un pueblo pequeño cerca de las montañas.',
           'La biblioteca cierra a las seis los viernes.',
           'Pasamos todo el fin de semana en la playa con los niños.',
           'El tren a Madrid llegó veinte minutos tarde esta mañana.',
           'En primavera florecen los cerezos junto al río.',
           '¿Me puedes pasar la sal y la pimienta, por favor?',
           'Mi abuela prepara una tarta de manzana todos los domingos.',
           'El museo abrió una sala nueva sobre barcos antiguos.',
           'Los niños jugaron en el jardín hasta la puesta del sol.',
           'No olvides cerrar las ventanas antes de salir.'],
    'it': ['Mio fratello vive in un piccolo paese vicino alle montagne.',
           'Abbiamo passato tutto il fine settimana al mare con i bambini.',
           'Il treno per Roma è arrivato con venti minuti di ritardo.',
           'In primavera i ciliegi fioriscono lungo il fiume.',
           'Mi passi il sale e il pepe, per favore?',
           'La nonna prepara una torta di mele ogni domenica.',
           'Il museo ha aperto una nuova sala dedicata alle navi antiche.',
           'I bambini hanno giocato in giardino fino al tramonto.',
           'Non dimenticare di chiudere le finestre prima di uscire.',
           'Stasera ceniamo da amici che abitano dall\'altra parte della città.'],
    'pt': ['O meu irmão vive numa pequena aldeia perto das montanhas.',
           'A biblioteca fecha às seis horas às sextas-feiras.',
           'Passámos o fim de semana inteiro na praia com as crianças.',
           'O comboio para Lisboa chegou com vinte minutos de atraso.',
           'Na primavera, as cerejeiras florescem ao longo do rio.',
           'Podes passar-me o sal e a pimenta, por favor?',
           'O museu abriu uma sala nova sobre navios antigos.',
           'As crianças brincaram no jardim até ao pôr do sol.',
           'Não te esqueças de fechar as janelas antes de saíres.',
           'Hoje à noite jantamos em casa de uns amigos do outro lado da cidade.'],
    'nl': ['Mijn broer woont in een klein dorp vlak bij de bergen.',
           'De bibliotheek gaat op vrijdag om zes uur dicht.',
           'We hebben het hele weekend aan zee doorgebracht met de kinderen.',
           'De trein naar Amsterdam had vanochtend twintig minuten vertraging.',
           'In de lente bloeien de kersenbomen langs de rivier.',
           'Kun je mij het zout en de peper even aangeven?',
           'Mijn oma bakt elke zondag een appeltaart.',
           'Het museum heeft een nieuwe zaal over oude schepen geopend.',
           'De kinderen speelden in de tuin tot de zon onderging.',
           'Vergeet niet de ramen dicht te doen voordat je weggaat.'],
}

#: voice -> the sentences of its passage.
PASSAGES = {voice: PAUSED_SENTENCES[voice] + _MORE[voice] for voice in PAUSED_SENTENCES}


def passage_speech(folder: pathlib.Path, voice: str) -> tuple:
    """Return (samples, rate) of PASSAGES[voice] read with GAP_S between the sentences."""
    import soundfile
    parts = []
    for i, text in enumerate(PASSAGES[voice]):
        y, sr = soundfile.read(str(espeak(folder / f'{voice}_passage_{i}.wav', text,
                                          voice=voice)))
        parts += [y, np.zeros(int(round(GAP_S * sr)))]
    return np.concatenate(parts), sr
