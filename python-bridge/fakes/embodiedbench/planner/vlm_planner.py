"""FAKE VLMPlanner: the real one's constructor signature, attributes and ``process_prompt`` structure (written from
``embodiedbench/planner/vlm_planner.py`` at b247936: the first turn formats the system prompt with the last id,
the action list and the first ``n_shot`` examples; later turns repeat it, with the examples' headers spaced
twice, then list the executed actions with their feedback; the instruction's trailing period is stripped), with
placeholder sentences where the real one has its own. It builds no model client."""


class VLMPlanner():
    def __init__(self, model_name, model_type, actions, system_prompt, examples, n_shot=0, obs_key='head_rgb',
                 chat_history=False, language_only=False, use_feedback=True, multistep=0, tp=1, kwargs={}):
        self.model_name = model_name
        self.obs_key = obs_key
        self.system_prompt = system_prompt
        self.examples = examples
        self.n_shot = n_shot
        self.chat_history = chat_history
        self.set_actions(actions)
        self.model_type = model_type
        self.use_feedback = use_feedback
        self.multistep = multistep
        self.planner_steps = 0
        self.output_json_error = 0
        self.language_only = language_only

    def set_actions(self, actions):
        self.actions = actions
        self.available_action_str = self.get_availabel_action_prompt(actions)

    def get_availabel_action_prompt(self, available_actions):
        text = ''
        for i in range(len(available_actions)):
            text += '\naction id ' + str(i) + ': ' + str(available_actions[i])
            if i < len(available_actions) - 1:
                text += ', '
        return text

    def _head(self, spacing):
        if self.n_shot >= 1:
            shown = '\n\n'.join([f'## FAKE example heading{spacing}{i}: \n {x}' for i, x in enumerate(self.examples[:self.n_shot])])
        else:
            shown = ''
        return self.system_prompt.format(len(self.actions) - 1, self.available_action_str, shown)

    def process_prompt(self, user_instruction, prev_act_feedback=[]):
        user_instruction = user_instruction.rstrip('.')
        last = len(self.actions) - 1
        if len(prev_act_feedback) == 0:
            prompt = self._head(' ')
            prompt += f'\n\n## FAKE instruction line: {user_instruction}.'
            if self.language_only:
                prompt += f" FAKE first-turn request, language only (0 ~ {last})."
            else:
                prompt += f" FAKE first-turn request, with the image (0 ~ {last})."
            return prompt
        if self.chat_history:
            prompt = f'FAKE short instruction line: {user_instruction}.'
        else:
            prompt = self._head('  ')
            prompt += f'\n\n## FAKE instruction line: {user_instruction}.'
        prompt += '\n\n FAKE history heading:'
        for i, (action_id, feedback) in enumerate(prev_act_feedback):
            if self.use_feedback:
                prompt += '\nFAKE step {}, id {}, {}, feedback: {}'.format(i, action_id, self.actions[action_id], feedback)
            else:
                prompt += '\nFAKE step {}, id {}, {}'.format(i, action_id, self.actions[action_id])
        told = 'FAKE feedback clause ' if self.use_feedback else ''
        if self.language_only:
            prompt += f"\n\n FAKE re-plan request, language only, for '{user_instruction}', {told}(0 ~ {last})."
        else:
            prompt += f"\n\n FAKE re-plan request, with the image, for '{user_instruction}', {told}(0 ~ {last})."
        return prompt
