<?xml version="1.0"?>
<scene>
    <shape type="rectangle"/>
</scene>
