<!-- An included file must be a scene of its own; this one is a bare shape. -->
<shape type="rectangle"/>
